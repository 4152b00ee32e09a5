"""A motion of the platform sampled in time: what the planner produces and a controller tracks.

A `Motion` is **sample-first**, (N, 6) a field, as a time series is read and written; the
mechanism's batched leg terms are component-first, (6, N) (`hexjax.mechanism.kinematics`):
the two meet where a motion's poses go through them transposed (`motion.pose.T`, in
`hexjax.planning.trajectory`).
"""

from typing import NamedTuple

from jaxtyping import Array, Float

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

    t: Float[Array, "*n"]
    pose: Float[Array, "*n 6"]
    pose_dot: Float[Array, "*n 6"]
    pose_ddot: Float[Array, "*n 6"]
    q: Float[Array, "*n 6"]
    q_dot: Float[Array, "*n 6"]
    q_ddot: Float[Array, "*n 6"]
    tau: Float[Array, "*n 6"] | None = None
