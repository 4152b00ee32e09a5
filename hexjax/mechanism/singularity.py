"""Singularity measures (SPEC §2), scalars per pose in [0, 1], 0 at a singularity.

Loop closure of leg i: `φ_i(q_i, X) = |B_i(X) − D_i(q_i)|² − s² = 0`.

- **Type I (serial)**: `∂φ/∂q` is diagonal, `∂φ_i/∂q_i = −2 a s (û_i · t̂_i)` with `û_i` the
  rod direction and `t̂_i` the crank tip's direction of motion. The measure is
  `min_i |û_i · t̂_i|`: 0 when a rod is aligned with its crank (IK margin 0), 1 when every rod
  is perpendicular to its crank.
- **Type II (parallel)**: the rows of `∂φ/∂X` in twist coordinates (translation δp, small
  rotation δθ) are `2 s [û_i, (R b_i × û_i)]`, the Plücker lines of the rods. With rotation
  scaled by a characteristic length L, the measure is the inverse condition number
  `σ_min/σ_max` of `[û_i, (R b_i × û_i)/L]`: 0 where the platform gains a freedom.

Both are written on the leg terms of `kinematics.legs`, component-first: one pose (6,) gives
a scalar, poses (6, ...) give (...); `plucker_lines` is the one Plücker matrix, also of the
torque solve in `sampled.crank_motion`.
"""

import jax
import jax.numpy as jnp
from jaxtyping import Array, ArrayLike, Float

from hexjax.mechanism.geometry import Geometry
from hexjax.mechanism.kinematics import Legs, legs
from hexjax.mechanism.linalg import inverse_condition
from hexjax.mechanism.rotations import cross, dot


def _rod_directions(legs: Legs) -> jax.Array:
    """(3, 6, ...) unit rod directions û_i, crank tip to plate."""
    return legs.rods * jax.lax.rsqrt(dot(legs.rods, legs.rods))[None]


def plucker_lines(legs: Legs, length: Float[ArrayLike, ""]) -> Float[Array, "6 6 ..."]:
    """(6, 6, ...) `Âᵀ`: column i the homogenised Plücker line `[û_i, (r_i × û_i)/L]` of rod i.

    Component-first (line coordinate, leg, then the sample axes of `legs`); L in m.
    """
    unit = _rod_directions(legs)
    return jnp.concatenate([unit, cross(legs.arms, unit) / length])


def type1_measure(geom: Geometry, pose: Float[ArrayLike, "6 ..."]) -> Float[Array, "..."]:
    """() serial-singularity measure `min_i |û_i · t̂_i|` at pose (6,) ((...) at poses (6, ...));
    0 at a singularity."""
    state = legs(geom, pose)
    return jnp.min(jnp.abs(dot(_rod_directions(state), state.crank_normal)), axis=0)


def plucker_matrix(
    geom: Geometry, pose: Float[ArrayLike, "6"], length: Float[ArrayLike, ""]
) -> Float[Array, "6 6"]:
    """(6, 6) rows `[û_i, (R b_i × û_i)/L]`: `∂φ/∂X` in twist coordinates, homogenised by L (m),
    at pose (6,)."""
    return plucker_lines(legs(geom, pose), length).T


def type2_measure(
    geom: Geometry, pose: Float[ArrayLike, "6 ..."], length: Float[ArrayLike, ""]
) -> Float[Array, "..."]:
    """() parallel-singularity measure `σ_min/σ_max` of `plucker_matrix`; 0 at a singularity.

    Args:
      geom: hexapod geometry.
      pose: (6,) pose (or (6, ...), sample axes trailing: the measure is then (...)).
      length: () characteristic length L, m.
    """
    return legs_type2_measure(legs(geom, pose), length)


def legs_type2_measure(legs: Legs, length: Float[ArrayLike, ""]) -> Float[Array, "..."]:
    """(...) `type2_measure` from the leg terms of poses (6, ...) (`kinematics.legs`), for a
    caller that has them already; L in m."""
    return inverse_condition(plucker_lines(legs, length))
