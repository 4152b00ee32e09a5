"""MuJoCo MJX, imported without its notices about the optional Warp backend.

`from mujoco import mjx` prints "Failed to import warp: No module named 'warp'" and "Failed
to import mujoco_warp: …" (plain `print`s in `mujoco/mjx/warp/__init__.py`) wherever NVIDIA
Warp is not installed. hexjax uses MJX's JAX backend only, so those two lines say nothing;
every hexjax module takes `mjx` from here (`from hexjax.mjx.mujoco_mjx import mjx`), which drops
exactly them and prints anything else the import prints.
"""

import contextlib
import io
import types

__all__ = ["mjx", "without_warp_notices"]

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
