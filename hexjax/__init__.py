"""hexjax: a 6-RSS rotary Stewart platform in JAX.

Kinematics, singularities, workspace, dynamics, B-spline trajectories planned by MOPSO,
and adaptive sliding-mode control, as pure, batched, differentiable JAX functions.

A config file becomes the library's pytrees at the edge:
`hexjax.geometry_of(hexjax.load_config(path))` is its `Geometry`, `hexjax.model_of(config)` its
dynamic `Model` (`hexjax.config.convert` has the others).
"""

from hexjax._version import __version__
from hexjax.config import Config, load_config
from hexjax.config.convert import geometry as geometry_of
from hexjax.config.convert import model as model_of
from hexjax.errors import ConfigError, InputError, UnreachablePoseError
from hexjax.mechanism.geometry import Geometry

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
