"""Desired motions for the controllers: poses in time, and crank angles by IK (SPEC §7).

A `Reference` holds the desired pose and its two time derivatives at every control step, and
the crank angles, speeds and accelerations `q_d, q̇_d, q̈_d` that follow from them through the
closed-form inverse kinematics by forward-mode autodiff (`kinematics.joint_motion`). Sources:

- `thesis_test_path`: the Chapter 5.2 test path, a closed-form function of time, whose pose
  derivatives are exact (autodiff in t);
- `interpolate_poses`: any sampled pose path (a CSV, a MOPSO pick), through a cubic spline
  whose derivatives are exact for the interpolant; held at its last pose after its end.

`check_reachable` is the edge check: it raises, naming the first unreachable time, instead of
letting the IK clip silently.
"""

import csv
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from scipy.interpolate import CubicSpline

from hexjax import kinematics
from hexjax.geometry import Geometry

__all__ = [
    "POSE_COLUMNS",
    "Reference",
    "check_reachable",
    "interpolate_poses",
    "joint_reference",
    "read_pose_csv",
    "sample_path",
    "thesis_test_path",
]

POSE_COLUMNS = ("x", "y", "z", "roll", "pitch", "yaw")

# Thesis Chapter 5.2: x = y = 100 sin δ mm, z = 40 sin δ mm, angles 0, δ from 0 to 4π.
THESIS_AMPLITUDES = np.array([0.1, 0.1, 0.04, 0.0, 0.0, 0.0])  # m, rad
THESIS_PHASE_END = 4 * np.pi  # δ_f, rad
THESIS_DURATION = 10.0  # t_f, s


class Reference(NamedTuple):
    """The desired motion at the control steps (leading axis N), or at one step (no axis).

    Attributes:
      time: (N,) s.
      pose: (N, 6) desired pose X_d, [x, y, z] m, [γ, β, α] rad.
      pose_dot: (N, 6) Ẋ_d, m/s and rad/s.
      pose_ddot: (N, 6) Ẍ_d, m/s² and rad/s².
      q: (N, 6) desired crank angles q_d, rad.
      q_dot: (N, 6) q̇_d, rad/s.
      q_ddot: (N, 6) q̈_d, rad/s².
    """

    time: jax.Array
    pose: jax.Array
    pose_dot: jax.Array
    pose_ddot: jax.Array
    q: jax.Array
    q_dot: jax.Array
    q_ddot: jax.Array


def thesis_test_path(t: jax.Array, scale: float = 1.0) -> jax.Array:
    """(6,) pose of the thesis test path (Chapter 5.2) at time `t` () s.

    `X(t) = scale · A sin δ(t)`, `δ = 4π t / 10 s`, A = [100, 100, 40] mm, angles 0 (`scale`
    < 1 shrinks it into a smaller workspace). A run shorter than 10 s tracks its beginning.
    """
    phase = THESIS_PHASE_END * t / THESIS_DURATION
    amplitudes = scale * jnp.asarray(THESIS_AMPLITUDES, dtype=jnp.result_type(t, float))
    return amplitudes * jnp.sin(phase)


def sample_path(
    path: Callable[[jax.Array], jax.Array], times: jax.Array
) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Pose, velocity and acceleration of a pose path `X(t)` at `times` (N,), by autodiff in t.

    Args:
      path: t () s -> pose (6,), differentiable twice.
      times: (N,) s.

    Returns:
      X (N, 6), Ẋ (N, 6), Ẍ (N, 6), SI.
    """

    def derivatives(t):
        velocity = lambda s: jax.jvp(path, (s,), (jnp.ones_like(s),))
        (pose, pose_dot), (_, pose_ddot) = jax.jvp(velocity, (t,), (jnp.ones_like(t),))
        return pose, pose_dot, pose_ddot

    return jax.vmap(derivatives)(times)


def interpolate_poses(
    sample_times: np.ndarray, poses: np.ndarray, times: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pose, velocity and acceleration of a sampled pose path, by cubic-spline interpolation.

    Times after the last sample hold the last pose at rest; times before the first are an error.

    Args:
      sample_times: (M,) increasing, s.
      poses: (M, 6) SI.
      times: (N,) where to evaluate, s, starting at or after `sample_times[0]`.

    Returns:
      X (N, 6), Ẋ (N, 6), Ẍ (N, 6), SI.
    """
    sample_times, poses, times = map(np.asarray, (sample_times, poses, times))
    if np.any(np.diff(sample_times) <= 0):
        raise ValueError("pose samples: times must increase strictly")
    if times[0] < sample_times[0]:
        raise ValueError(f"pose samples start at t = {sample_times[0]} s, after t = {times[0]} s")
    spline = CubicSpline(sample_times, poses, axis=0)
    inside = np.minimum(times, sample_times[-1])
    moving = (times <= sample_times[-1])[:, None]
    return (
        spline(inside),
        np.where(moving, spline(inside, 1), 0.0),
        np.where(moving, spline(inside, 2), 0.0),
    )


def joint_reference(
    geom: Geometry, times: jax.Array, pose: jax.Array, pose_dot: jax.Array, pose_ddot: jax.Array
) -> Reference:
    """The `Reference` of a task-space motion: crank motion by IK and autodiff (SPEC §2).

    Args:
      geom: hexapod geometry.
      times: (N,) s.
      pose, pose_dot, pose_ddot: (N, 6) desired pose and its derivatives, SI.

    Returns:
      the `Reference`.
    """
    q, q_dot, q_ddot = jax.vmap(lambda *x: kinematics.joint_motion(geom, *x))(
        pose, pose_dot, pose_ddot
    )
    return Reference(
        jnp.asarray(times),
        jnp.asarray(pose),
        jnp.asarray(pose_dot),
        jnp.asarray(pose_ddot),
        q,
        q_dot,
        q_ddot,
    )


def check_reachable(geom: Geometry, reference: Reference) -> None:
    """Raise `kinematics.UnreachablePoseError` at the first time a leg cannot reach the path.

    For the edge (CLI, files), never inside traced code.
    """
    margins = np.asarray(jax.vmap(lambda p: kinematics.ik_margin(geom, p))(reference.pose))
    bad = np.flatnonzero(~np.all(margins > 0, axis=-1))
    if bad.size:
        first = int(bad[0])
        try:
            kinematics.check_reachable(geom, np.asarray(reference.pose[first]))
        except kinematics.UnreachablePoseError as err:
            raise kinematics.UnreachablePoseError(
                f"the desired path leaves the reachable workspace at t = "
                f"{float(reference.time[first]):.3f} s ({bad.size} of {margins.shape[0]} samples "
                f"unreachable): {err}"
            ) from None


def read_pose_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read a pose path from CSV with a header naming at least `t, x, y, z, roll, pitch, yaw`.

    Values in SI (s, m, rad); other columns (a planner's `q1…`) are ignored.

    Returns:
      times (M,) s and poses (M, 6) SI.

    Raises:
      ValueError: naming the missing columns or the unreadable file.
    """
    path = Path(path)
    with path.open(newline="") as file:
        rows = list(csv.DictReader(file))
    wanted = ("t", *POSE_COLUMNS)
    missing = [c for c in wanted if not rows or c not in rows[0]]
    if missing:
        raise ValueError(f"{path}: needs columns {', '.join(wanted)}; missing {', '.join(missing)}")
    table = np.array([[float(row[c]) for c in wanted] for row in rows])
    return table[:, 0], table[:, 1:]
