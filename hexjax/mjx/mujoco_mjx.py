"""MuJoCo MJX, imported without its notices about the optional Warp backend.

`from mujoco import mjx` prints "Failed to import warp: No module named 'warp'" and "Failed
to import mujoco_warp: …" (plain `print`s in `mujoco/mjx/warp/__init__.py`) wherever NVIDIA
Warp is not installed. hexjax runs MJX's JAX pipeline unless a plant asks for Warp
(`hexjax.mjx.plant.make_hexapod(impl="warp")`, which checks for it), so those two lines say
nothing. Every hexjax module takes `mjx` from here (`from hexjax.mjx.mujoco_mjx import mjx`),
which drops exactly them and prints anything else the import prints; `require_warp` is the
check, and it quiets Warp's own notices of kernels loaded.
"""

import contextlib
import io
import types

from hexjax.errors import InputError

__all__ = ["mjx", "require_warp", "without_warp_notices"]

_NOTICES = ("Failed to import warp:", "Failed to import mujoco_warp:")


def without_warp_notices(text: str) -> str:
    """`text` less its lines that are MJX's notices of a missing Warp backend."""
    lines = text.splitlines(keepends=True)
    return "".join(line for line in lines if not line.startswith(_NOTICES))


def _import_mjx() -> types.ModuleType:
    """`mujoco.mjx`, its stdout during the import less the Warp notices."""
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        from mujoco import mjx
    print(without_warp_notices(printed.getvalue()), end="")
    return mjx


mjx = _import_mjx()


def require_warp() -> None:
    """Check that MJX can run on MuJoCo Warp, and quiet Warp's log of kernels loaded.

    Raises:
      InputError: `warp-lang` is missing (MJX pins its version: `mujoco-mjx[warp]`).
    """
    from mujoco.mjx import warp as mjx_warp

    if not mjx_warp.WARP_INSTALLED:
        raise InputError(
            'MJX on MuJoCo Warp needs NVIDIA Warp: pip install "mujoco-mjx[warp]" (the '
            "warp-lang version MJX pins); or set simulation.plant.mjx_impl: jax"
        )
    mjx_warp.warp.config.quiet = True
