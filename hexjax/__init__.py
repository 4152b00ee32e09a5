"""hexjax: a 6-RSS rotary Stewart platform in JAX.

Kinematics, singularities, workspace, dynamics, B-spline trajectories planned by MOPSO,
and adaptive sliding-mode control, as pure, batched, differentiable JAX functions.

A config file becomes the library's pytrees at the edge:
`hexjax.geometry_of(hexjax.load_config(path))` is its `Geometry`, `hexjax.model_of(config)` its
dynamic `Model` (`hexjax.config.convert` has the others).

The names below are imported when first used, so that importing the package (as the `hexjax`
command does, `hexjax.__main__`) costs nothing until JAX is needed.
"""

import importlib

from hexjax._version import __version__
from hexjax.errors import ConfigError, InputError, UnreachablePoseError

# A name of the package's API -> (its module, its name there); imported at first use.
_LAZY = {
    "Config": ("hexjax.config", "Config"),
    "load_config": ("hexjax.config", "load_config"),
    "geometry_of": ("hexjax.config.convert", "geometry"),
    "model_of": ("hexjax.config.convert", "model"),
    "Geometry": ("hexjax.mechanism.geometry", "Geometry"),
}

__all__ = [
    "__version__",
    "Config",
    "ConfigError",
    "Geometry",
    "InputError",
    "UnreachablePoseError",
    "geometry_of",
    "load_config",
    "model_of",
]


def __getattr__(name: str):
    if name not in _LAZY:
        raise AttributeError(f"module 'hexjax' has no attribute {name!r}")
    module, attribute = _LAZY[name]
    value = getattr(importlib.import_module(module), attribute)
    globals()[name] = value  # once
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})
