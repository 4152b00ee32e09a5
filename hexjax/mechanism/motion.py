"""A motion of the platform sampled in time: what the planner produces and a controller tracks."""

from typing import NamedTuple

import jax

__all__ = ["Motion"]


class Motion(NamedTuple):
    """A motion at N instants (leading axis N), or at one instant (no axis); SI.

    Attributes:
      t: (N,) time, s.
      pose, pose_dot, pose_ddot: (N, 6) pose ([x, y, z] m, [γ, β, α] rad) and its first two
        time derivatives.
      q, q_dot, q_ddot: (N, 6) crank angles rad, speeds rad/s, accelerations rad/s².
      tau: (N, 6) crank torques that drive it, N·m; None where not computed (a desired
        motion for a controller, `hexjax.control.reference`).
    """

    t: jax.Array
    pose: jax.Array
    pose_dot: jax.Array
    pose_ddot: jax.Array
    q: jax.Array
    q_dot: jax.Array
    q_ddot: jax.Array
    tau: jax.Array | None = None
