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
"""

import jax
import jax.numpy as jnp

from hexjax.geometry import Geometry, base_joints, crank_axes, platform_joints_local
from hexjax.kinematics import crank_tips, inverse_kinematics, platform_joints
from hexjax.linalg import inverse_condition
from hexjax.rotations import euler_zyx_to_matrix, rotate


def _rod_directions(geom: Geometry, pose: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Crank angles q (6,) and unit rod directions û_i (6, 3) from crank tip to plate."""
    q = inverse_kinematics(geom, pose)
    rods = platform_joints(geom, pose) - crank_tips(geom, q)
    return q, rods / jnp.linalg.norm(rods, axis=-1, keepdims=True)


def type1_measure(geom: Geometry, pose: jax.Array) -> jax.Array:
    """() serial-singularity measure `min_i |û_i · t̂_i|` at pose (6,); 0 at a singularity."""
    q, rod = _rod_directions(geom, pose)
    arm = (crank_tips(geom, q) - base_joints(geom)) / geom.crank_length
    tip_motion = jnp.cross(crank_axes(geom), arm)
    return jnp.min(jnp.abs(jnp.sum(rod * tip_motion, axis=-1)))


def plucker_matrix(geom: Geometry, pose: jax.Array, length: jax.Array) -> jax.Array:
    """(6, 6) rows `[û_i, (R b_i × û_i)/L]`: `∂φ/∂X` in twist coordinates, homogenised by L (m)."""
    _, rod = _rod_directions(geom, pose)
    arms = rotate(euler_zyx_to_matrix(pose[3:]), platform_joints_local(geom))
    return jnp.concatenate([rod, jnp.cross(arms, rod) / length], axis=-1)


def type2_measure(geom: Geometry, pose: jax.Array, length: jax.Array) -> jax.Array:
    """() parallel-singularity measure `σ_min/σ_max` of `plucker_matrix`; 0 at a singularity.

    Args:
      geom: hexapod geometry.
      pose: (6,) pose.
      length: () characteristic length L, m.
    """
    return inverse_condition(plucker_matrix(geom, pose, length))
