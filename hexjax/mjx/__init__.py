"""The MuJoCo plant (SPEC §6): the MJCF model built from the dynamic model, and its MJX plant.

`mjcf` writes the MuJoCo model of a `Geometry` and `Model`; `plant` is the MJX plant that
`hexjax.control.closed_loop` can run in place of the analytic one; `mujoco_mjx` imports MJX
without its notices about the Warp backend. `plant` and `mujoco_mjx` are imported by name,
not here: they import MuJoCo, which fixes its OpenGL backend then (see `hexjax.viz`).
"""

from hexjax.mjx.mjcf import build as build
from hexjax.mjx.mjcf import write as write
