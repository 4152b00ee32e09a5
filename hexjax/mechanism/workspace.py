"""Workspace analysis (thesis Chapter 3.1, and beyond it).

A pose is *feasible* when every leg reaches (IK margin > 0), every crank is within the
servo's angle limit, every spherical joint within its cone, and the type II measure above
its threshold. This module gives those margins per pose, the thesis's single-axis scan
(one coordinate moves, the others stay at home), a Monte-Carlo estimate of the 6-D
feasible volume, and constant-orientation slices.
"""

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Bool, Float, Int

from hexjax.mechanism.geometry import Geometry
from hexjax.mechanism.kinematics import angle_between, legs, rod_in_joint_frames
from hexjax.mechanism.rotations import dot
from hexjax.mechanism.singularity import legs_type2_measure, type1_measure, type2_measure

AXES = ("x", "y", "z", "roll", "pitch", "yaw")


class PoseLimits(NamedTuple):
    """What bounds the feasible poses, SI; leaves may be arrays (differentiable).

    Attributes:
      angle_limit: () largest |λ_i|, rad.
      cone_limit: (2,) largest spherical-joint deflection, rad: crank-tip joints, platform joints.
      type2_threshold: () least type II measure.
      characteristic_length: () L of the type II measure, m.
    """

    angle_limit: jax.Array
    cone_limit: jax.Array
    type2_threshold: jax.Array
    characteristic_length: jax.Array


class PoseMargins(NamedTuple):
    """Margins of a pose, each () ((...) for poses (6, ...)) and > 0 iff that limit holds.

    Attributes:
      reach: least IK margin `1 − |Δ/ρ|` over the legs.
      servo_angle: `angle_limit − max |λ_i|`, rad.
      joint_cone: least `cone_limit − deflection` over the 12 joints, rad.
      type2: `type2_measure − type2_threshold`.
    """

    reach: jax.Array
    servo_angle: jax.Array
    joint_cone: jax.Array
    type2: jax.Array


LIMIT_NAMES = PoseMargins._fields


def _largest_angle(u: ArrayLike, v: ArrayLike) -> jax.Array:
    """(...) largest angle, rad, between vectors u and v (3, 6, ...) over the 6 legs.

    The angle of the pair with the least cosine only: one atan2 a pose, not six.
    """
    cosine = dot(u, v) * jax.lax.rsqrt(dot(u, u) * dot(v, v))
    legs_axis = jnp.arange(u.shape[1]).reshape((-1,) + (1,) * (cosine.ndim - 1))
    widest = legs_axis == jnp.argmin(cosine, axis=0)[None]  # one-hot over the legs
    u, v = (jnp.sum(jnp.where(widest[None], x, 0.0), axis=1) for x in (u, v))
    return angle_between(u, v, axis=0)


def pose_margins(
    geom: Geometry, limits: PoseLimits, pose: Float[ArrayLike, "6 ..."]
) -> PoseMargins:
    """The `PoseMargins` of pose (6,), each field (); or of poses (6, ...), each field (...).

    Reach, servo angle, spherical-joint cones (`kinematics.joint_cone_angles`: housings along
    the home rods) and the type II measure minus its threshold, from the one set of leg terms
    (`kinematics.legs`). The sample axes trail, so that the planner's (6, N) samples are
    elementwise loops (`hexjax.mechanism.path_dynamics`); `jax.vmap` batches single poses as well.
    """
    state = legs(geom, pose)
    home = legs(geom, jnp.zeros((6,) + (1,) * (pose.ndim - 1), pose.dtype))
    cones = [
        limit - _largest_angle(now, then)
        for limit, now, then in zip(
            limits.cone_limit,
            rod_in_joint_frames(geom, state),
            rod_in_joint_frames(geom, home),
            strict=True,
        )
    ]
    return PoseMargins(
        reach=1.0 - jnp.max(jnp.abs(state.reach_ratio), axis=0),
        servo_angle=limits.angle_limit - jnp.max(jnp.abs(state.crank_angles), axis=0),
        joint_cone=jnp.minimum(*cones),
        type2=legs_type2_measure(state, limits.characteristic_length) - limits.type2_threshold,
    )


def is_feasible(
    geom: Geometry, limits: PoseLimits, pose: Float[ArrayLike, "6 ..."]
) -> Bool[Array, "..."]:
    """() bool: every margin of pose (6,) is > 0 (NaN counts as infeasible); (...) of poses
    (6, ...)."""
    return jnp.all(jnp.stack(pose_margins(geom, limits, pose)) > 0, axis=0)


class AxisBounds(NamedTuple):
    """Single-axis scan result.

    Attributes:
      bounds: (6, 2) [lo, hi] per pose coordinate, SI (m, rad).
      limited_by: (6, 2) int, index into `LIMIT_NAMES` of the limit met at each bound
        (−1 where the scan reached its range without meeting one).
    """

    bounds: np.ndarray
    limited_by: np.ndarray


def single_axis_bounds(
    geom: Geometry,
    limits: PoseLimits,
    *,
    max_translation: float = 1.0,
    max_rotation: float = np.pi / 2,
    n_grid: int = 2001,
    n_bisect: int = 30,
) -> AxisBounds:
    """The thesis's workspace scan: move one coordinate from home, the others at 0.

    Along each of the 12 half-axes a grid of `n_grid` points finds the first infeasible
    pose; bisection between it and the last feasible one refines the bound to
    `range / n_grid / 2**n_bisect`. The bound is the extent of the feasible interval that
    contains home.

    Args:
      geom: hexapod geometry.
      limits: the limits that define feasibility.
      max_translation: scan range of x, y, z, m.
      max_rotation: scan range of roll, pitch, yaw, rad.
      n_grid: grid points per half-axis.
      n_bisect: bisection steps.

    Returns:
      `AxisBounds`.
    """
    signed, limited = _half_axis_extents_jit(
        geom, limits, max_translation, max_rotation, n_grid, n_bisect
    )
    signed, limited = np.asarray(signed), np.asarray(limited)
    return AxisBounds(
        bounds=np.stack([signed[:6], signed[6:]], axis=-1),
        limited_by=np.stack([limited[:6], limited[6:]], axis=-1),
    )


def half_axis_extents(
    geom: Geometry,
    limits: PoseLimits,
    max_translation: Float[ArrayLike, ""],
    max_rotation: Float[ArrayLike, ""],
    n_grid: int,
    n_bisect: int,
) -> tuple[Float[Array, "12"], Int[Array, "12"]]:
    """Traceable core of `single_axis_bounds` (vmap it over geometries or limits).

    Returns:
      signed (12,) extents along −x…−yaw then +x…+yaw, SI, and limited (12,) int indices
      into `LIMIT_NAMES` (−1: none met in range).
    """
    extent = jnp.array([max_translation] * 3 + [max_rotation] * 3)
    directions = jnp.concatenate([-jnp.eye(6), jnp.eye(6)]) * jnp.tile(extent, 2)[:, None]

    def feasible_at(direction, s):
        return is_feasible(geom, limits, s * direction)

    def one_half_axis(direction):
        s = jnp.linspace(0.0, 1.0, n_grid)
        ok = jax.vmap(lambda si: feasible_at(direction, si))(s)
        first_bad = jnp.argmin(ok)  # first False; 0 if all True
        all_ok = jnp.all(ok)
        lo = s[jnp.maximum(first_bad - 1, 0)]
        hi = s[first_bad]

        def bisect(_, bracket):
            a, b = bracket
            mid = 0.5 * (a + b)
            good = feasible_at(direction, mid)
            return jnp.where(good, mid, a), jnp.where(good, b, mid)

        lo, hi = jax.lax.fori_loop(0, n_bisect, bisect, (lo, hi))
        reach = jnp.where(all_ok, 1.0, lo)
        margins = jnp.stack(pose_margins(geom, limits, hi * direction))
        limited = jnp.where(all_ok | ~ok[0], -1, jnp.argmin(jnp.nan_to_num(margins, nan=-1.0)))
        return reach * jnp.sum(direction), limited

    return jax.vmap(one_half_axis)(directions)


_half_axis_extents_jit = jax.jit(half_axis_extents, static_argnums=(4, 5))


def sample_box(key: ArrayLike, box: Float[ArrayLike, "6 2"], n: int) -> Float[Array, "n 6"]:
    """(n, 6) poses uniform in box (6, 2) [lo, hi]."""
    u = jax.random.uniform(key, (n, 6), dtype=box.dtype)
    return box[None, :, 0] + u * (box[None, :, 1] - box[None, :, 0])


@jax.jit
def feasible_fraction(
    geom: Geometry, limits: PoseLimits, poses: Float[ArrayLike, "n 6"]
) -> Float[Array, ""]:
    """() fraction of poses (n, 6) that are feasible."""
    return jnp.mean(jax.vmap(lambda p: is_feasible(geom, limits, p))(poses))


class SliceMaps(NamedTuple):
    """Measures on a plane of poses at constant orientation.

    Attributes:
      u, v: (nu,), (nv,) grid coordinates along the two axes, SI.
      type1, type2: (nv, nu) measures, NaN where infeasible.
    """

    u: np.ndarray
    v: np.ndarray
    type1: np.ndarray
    type2: np.ndarray


def slice_maps(
    geom: Geometry,
    limits: PoseLimits,
    axes: tuple[int, int],
    extent: tuple[tuple[float, float], tuple[float, float]],
    n: int = 161,
) -> SliceMaps:
    """Type I and II measures on a grid over two pose coordinates, the others at 0.

    Args:
      geom: hexapod geometry.
      limits: feasibility limits; infeasible grid points are NaN.
      axes: the two pose coordinates spanned, e.g. (0, 1) for XY, (0, 2) for XZ.
      extent: [lo, hi] of each, SI.
      n: grid points per axis.
    """
    u = np.linspace(*extent[0], n)
    v = np.linspace(*extent[1], n)
    uu, vv = np.meshgrid(u, v)
    poses = np.zeros((uu.size, 6))
    poses[:, axes[0]] = uu.ravel()
    poses[:, axes[1]] = vv.ravel()
    t1, t2, ok = _measures(geom, limits, jnp.asarray(poses))
    ok = np.asarray(ok)
    shape = uu.shape
    return SliceMaps(
        u=u,
        v=v,
        type1=np.where(ok, np.asarray(t1), np.nan).reshape(shape),
        type2=np.where(ok, np.asarray(t2), np.nan).reshape(shape),
    )


@jax.jit
def _measures(geom, limits, poses):
    def one(p):
        return (
            type1_measure(geom, p),
            type2_measure(geom, p, limits.characteristic_length),
            is_feasible(geom, limits, p),
        )

    return jax.vmap(one)(poses)


class VolumeEstimate(NamedTuple):
    """Monte-Carlo estimate of the feasible set inside a box.

    Attributes:
      box: (6, 2) the sampled box, SI.
      fraction: feasible fraction of the samples.
      volume: fraction × box volume, m³·rad³.
      standard_error: binomial standard error of `fraction`.
      n_samples: number of poses sampled.
    """

    box: np.ndarray
    fraction: float
    volume: float
    standard_error: float
    n_samples: int


SAMPLE_CHUNK = 100_000  # poses of one vmapped call of `feasible_volume`


def sampled_count(n_samples: int, chunk: int = SAMPLE_CHUNK) -> int:
    """The poses `feasible_volume` samples for `n_samples`: rounded up to whole chunks."""
    return -(-n_samples // chunk) * chunk


def feasible_volume(
    geom: Geometry,
    limits: PoseLimits,
    box: np.ndarray,
    key: ArrayLike,
    n_samples: int = 1_000_000,
    chunk: int = SAMPLE_CHUNK,
    progress=None,
) -> VolumeEstimate:
    """Monte-Carlo feasible volume of the 6-D box, `n_samples` poses in vmapped chunks.

    Args:
      geom, limits: the hexapod and its limits.
      box: (6, 2) [lo, hi] per coordinate, SI.
      key: PRNG key.
      n_samples: poses sampled in all (rounded up to whole chunks).
      chunk: poses per vmapped call.
      progress: optional callable `progress(done, total)` called after each chunk.
    """
    box = np.asarray(box, dtype=float)
    n_chunks = sampled_count(n_samples, chunk) // chunk
    hits = 0.0
    for i, sub in enumerate(jax.random.split(key, n_chunks)):
        poses = sample_box(sub, jnp.asarray(box), chunk)
        hits += float(feasible_fraction(geom, limits, poses)) * chunk
        if progress is not None:
            progress(i + 1, n_chunks)
    n = sampled_count(n_samples, chunk)
    fraction = hits / n
    return VolumeEstimate(
        box=box,
        fraction=fraction,
        volume=fraction * float(np.prod(box[:, 1] - box[:, 0])),
        standard_error=float(np.sqrt(fraction * (1 - fraction) / n)),
        n_samples=n,
    )
