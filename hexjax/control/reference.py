"""Desired motions for the controllers: poses in time, and crank angles by IK (SPEC §7).

A desired `Motion` holds the pose and its two time derivatives at every control step, and
the crank angles, speeds and accelerations `q_d, q̇_d, q̈_d` that follow from them through the
closed-form inverse kinematics by forward-mode autodiff (`kinematics.joint_motion`); no
torques (the controller's model gives its own). Sources:

- `thesis_test_path`: the Chapter 5.2 test path, a closed-form function of time, whose pose
  derivatives are exact (autodiff in t);
- `multisine_path`: a six-axis multi-sine (every axis at once, a seed per path), also exact;
- `interpolate_poses`: any sampled pose path (a CSV read by `hexjax.files.pose_csv`, a MOPSO
  pick), through a cubic spline
  whose derivatives are exact for the interpolant; held at its last pose after its end.

`check_path_reachable` is the edge check: it raises, naming the first unreachable time, instead of
letting the IK clip silently.
"""

from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float
from scipy.interpolate import CubicSpline

from hexjax.errors import InputError
from hexjax.mechanism import kinematics
from hexjax.mechanism.geometry import Geometry
from hexjax.mechanism.motion import Motion

__all__ = [
    "POSE_COLUMNS",
    "check_path_reachable",
    "first_non_increasing",
    "interpolate_poses",
    "joint_reference",
    "multisine_path",
    "sample_path",
    "thesis_test_path",
]

POSE_COLUMNS = ("x", "y", "z", "roll", "pitch", "yaw")

# Thesis Chapter 5.2: x = y = 100 sin δ mm, z = 40 sin δ mm, angles 0, δ from 0 to 4π.
THESIS_AMPLITUDES = np.array([0.1, 0.1, 0.04, 0.0, 0.0, 0.0])  # m, rad
THESIS_PHASE_END = 4 * np.pi  # δ_f, rad
THESIS_DURATION = 10.0  # t_f, s


# A six-axis multi-sine: per axis, tones in this band (Hz) whose amplitudes add up to these.
MULTISINE_AMPLITUDES = np.array([0.06, 0.06, 0.025, *np.radians([4.0, 4.0, 4.0])])  # m, rad
MULTISINE_BAND = (0.1, 0.5)  # Hz
MULTISINE_TONES = 3


def multisine_path(
    t: Float[ArrayLike, ""],
    seed: int = 0,
    scale: float = 1.0,
    band: tuple[float, float] = MULTISINE_BAND,
) -> Float[Array, "6"]:
    """(6,) pose of a six-axis multi-sine at time `t` () s, at home at t = 0.

    `X_j(t) = scale · A_j Σ_k w_jk (sin(2π f_jk t + φ_jk) − sin φ_jk) / 2`, with
    `MULTISINE_TONES` frequencies f_jk in `band` (Hz), phases φ_jk and weights
    w_jk (Σ_k w_jk = 1) drawn from `seed`; so |X_j| ≤ scale · A_j (`MULTISINE_AMPLITUDES`). Every
    axis moves at once, unlike the thesis path; another seed is another path. The draws do not
    depend on `band`: a band k times `MULTISINE_BAND` runs the same path k times faster.
    """
    rng = np.random.default_rng(seed)
    shape = (6, MULTISINE_TONES)
    lo, hi = band
    frequency = lo + (hi - lo) * rng.uniform(0.0, 1.0, shape)
    phase = rng.uniform(0.0, 2 * np.pi, shape)
    weight = rng.uniform(0.5, 1.0, shape)
    weight = 0.5 * scale * MULTISINE_AMPLITUDES[:, None] * weight / weight.sum(1, keepdims=True)
    dtype = jnp.result_type(t, float)
    waves = jnp.sin(2 * np.pi * jnp.asarray(frequency, dtype) * t + phase) - np.sin(phase)
    return jnp.sum(jnp.asarray(weight, dtype) * waves, axis=1)


def thesis_test_path(t: Float[ArrayLike, ""], scale: float = 1.0) -> Float[Array, "6"]:
    """(6,) pose of the thesis test path (Chapter 5.2) at time `t` () s.

    `X(t) = scale · A sin δ(t)`, `δ = 4π t / 10 s`, A = [100, 100, 40] mm, angles 0 (`scale`
    < 1 shrinks it into a smaller workspace). A run shorter than 10 s tracks its beginning.
    """
    phase = THESIS_PHASE_END * t / THESIS_DURATION
    amplitudes = scale * jnp.asarray(THESIS_AMPLITUDES, dtype=jnp.result_type(t, float))
    return amplitudes * jnp.sin(phase)


def sample_path(
    path: Callable[[jax.Array], jax.Array], times: Float[ArrayLike, " N"]
) -> tuple[Float[Array, "N 6"], Float[Array, "N 6"], Float[Array, "N 6"]]:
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
    sample_times: Float[ArrayLike, " M"],
    poses: Float[ArrayLike, "M 6"],
    times: Float[ArrayLike, " N"],
) -> tuple[Float[np.ndarray, "N 6"], Float[np.ndarray, "N 6"], Float[np.ndarray, "N 6"]]:
    """Pose, velocity and acceleration of a sampled pose path, by cubic-spline interpolation.

    Times after the last sample hold the last pose at rest; times before the first are an error.

    Args:
      sample_times: (M,) increasing, s.
      poses: (M, 6) SI.
      times: (N,) where to evaluate, s, starting at or after `sample_times[0]`.

    Returns:
      X (N, 6), Ẋ (N, 6), Ẍ (N, 6), SI.

    Raises:
      InputError: sample times that do not increase strictly, or start after `times[0]`.
    """
    sample_times, poses, times = map(np.asarray, (sample_times, poses, times))
    back = first_non_increasing(sample_times)
    if back is not None:
        raise InputError(
            f"pose samples: times must increase strictly; sample {back + 1} (1-based) at "
            f"t = {sample_times[back]:g} s follows t = {sample_times[back - 1]:g} s"
        )
    if times[0] < sample_times[0]:
        raise InputError(f"pose samples start at t = {sample_times[0]} s, after t = {times[0]} s")
    spline = CubicSpline(sample_times, poses, axis=0)
    inside = np.minimum(times, sample_times[-1])
    moving = (times <= sample_times[-1])[:, None]
    return (
        spline(inside),
        np.where(moving, spline(inside, 1), 0.0),
        np.where(moving, spline(inside, 2), 0.0),
    )


def joint_reference(
    geom: Geometry,
    times: Float[ArrayLike, " N"],
    pose: Float[ArrayLike, "N 6"],
    pose_dot: Float[ArrayLike, "N 6"],
    pose_ddot: Float[ArrayLike, "N 6"],
) -> Motion:
    """The desired `Motion` of a task-space motion: crank motion by IK and autodiff (SPEC §2).

    Args:
      geom: hexapod geometry.
      times: (N,) s.
      pose, pose_dot, pose_ddot: (N, 6) desired pose and its derivatives, SI.

    Returns:
      the `Motion` (no torques).
    """
    q, q_dot, q_ddot = jax.vmap(lambda *x: kinematics.joint_motion(geom, *x))(
        pose, pose_dot, pose_ddot
    )
    return Motion(
        jnp.asarray(times),
        jnp.asarray(pose),
        jnp.asarray(pose_dot),
        jnp.asarray(pose_ddot),
        q,
        q_dot,
        q_ddot,
    )


def check_path_reachable(geom: Geometry, motion: Motion) -> None:
    """Raise `kinematics.UnreachablePoseError` at the first time a leg cannot reach the path.

    For the edge (CLI, files), never inside traced code.
    """
    margins = np.asarray(jax.vmap(lambda p: kinematics.ik_margin(geom, p))(motion.pose))
    bad = np.flatnonzero(~np.all(margins > 0, axis=-1))
    if bad.size:
        first = int(bad[0])
        try:
            kinematics.check_reachable(geom, np.asarray(motion.pose[first]))
        except kinematics.UnreachablePoseError as err:
            raise kinematics.UnreachablePoseError(
                f"the desired path leaves the reachable workspace at t = "
                f"{float(motion.t[first]):.3f} s ({bad.size} of {margins.shape[0]} samples "
                f"unreachable): {err}"
            ) from None


def first_non_increasing(times: np.ndarray) -> int | None:
    """The index of the first time not after the one before it, or None if they increase."""
    back = np.flatnonzero(np.diff(times) <= 0)
    return int(back[0]) + 1 if back.size else None
