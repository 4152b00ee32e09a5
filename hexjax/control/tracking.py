"""Tracking figures of closed-loop runs (SPEC §7): pose errors in display units, RMSE, largest
error, chattering and torque over a run's healthy steps.

`figures` takes a `hexjax.control.closed_loop.Rollout` (any leading batch axes) and its desired
motion; `pose_errors` is the error of poses in mm and degrees, angles wrapped.
"""

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
from jaxtyping import Array, ArrayLike, Float

from hexjax.control.closed_loop import Rollout
from hexjax.mechanism import kinematics
from hexjax.mechanism.motion import Motion

__all__ = ["DISPLAY", "Figures", "figures", "pose_errors"]

DISPLAY = (1e3, 1e3, 1e3, 180 / math.pi, 180 / math.pi, 180 / math.pi)  # SI → mm, deg


class Figures(NamedTuple):
    """Tracking figures of a run over its healthy steps (those before divergence).

    Attributes:
      rmse: (6,) RMSE of the plate pose against the desired pose, mm (x, y, z) and deg.
      max_error: (6,) largest |error|, mm and deg.
      chattering: () total variation of the commanded torque per second, summed over the
        servos, N·m/s.
      max_abs_torque: () largest |τ| commanded, N·m.
      diverged: () bool.
      healthy_steps: () int, the steps the figures cover (≥ 1).
    """

    rmse: jax.Array
    max_error: jax.Array
    chattering: jax.Array
    max_abs_torque: jax.Array
    diverged: jax.Array
    healthy_steps: jax.Array


def pose_errors(
    pose: Float[ArrayLike, "... 6"], desired_pose: Float[ArrayLike, "... 6"]
) -> Float[Array, "... 6"]:
    """(..., 6) `pose − desired_pose` in mm (x, y, z) and deg, angles wrapped to (−180°, 180°].

    Args:
      pose, desired_pose: (..., 6) poses, SI.
    """
    error = pose - desired_pose
    error = jnp.concatenate([error[..., :3], kinematics.wrap_angle(error[..., 3:])], axis=-1)
    return error * jnp.asarray(DISPLAY, error.dtype).reshape((1,) * (error.ndim - 1) + (6,))


def figures(rollout: Rollout, desired: Motion, dt: float) -> Figures:
    """The `Figures` of a rollout against its desired motion (any leading batch axes; a
    desired motion without them is every run's).

    Angles' errors are wrapped to (−180°, 180°]; a diverged run is judged on the steps before
    it diverged (so its figures are finite), a run that diverges at once on its first step.
    """
    n_steps = desired.t.shape[-1]
    steps = jnp.maximum(rollout.diverged_step, 1)[..., None]
    healthy = jnp.arange(n_steps).reshape((1,) * (steps.ndim - 1) + (n_steps,)) < steps  # (..., N)
    desired_pose = jnp.broadcast_to(desired.pose, rollout.trace.pose.shape)
    error = jnp.abs(pose_errors(rollout.trace.pose, desired_pose))
    error = jnp.where(healthy[..., None], error, 0.0)
    tau = jnp.where(healthy[..., None], rollout.trace.tau, 0.0)
    steps = steps[..., 0]
    variation = jnp.where(healthy[..., 1:, None], jnp.abs(jnp.diff(tau, axis=-2)), 0.0)
    return Figures(
        rmse=jnp.sqrt(jnp.sum(error**2, axis=-2) / steps[..., None]),
        max_error=jnp.max(error, axis=-2),
        chattering=jnp.sum(variation, axis=(-2, -1)) / (steps * dt),
        max_abs_torque=jnp.max(jnp.abs(tau), axis=(-2, -1)),
        diverged=rollout.diverged,
        healthy_steps=steps,
    )
