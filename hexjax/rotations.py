"""Rotations in ZYX Euler angles (thesis Eq. 2-3) and angular velocity.

Angles are ordered as in a pose, `[γ, β, α]`: roll about x, pitch about y, yaw about z,
with `R = Rz(α) Ry(β) Rx(γ)`. All functions act on one set of angles; callers vmap.
"""

import jax
import jax.numpy as jnp

# Full float32 accuracy on accelerators, whose default matmul precision is lower (TF32/bf16).
HIGHEST = jax.lax.Precision.HIGHEST


def euler_zyx_to_matrix(angles: jax.Array) -> jax.Array:
    """Rotation matrix of ZYX Euler angles.

    Args:
      angles: (3,) [roll γ, pitch β, yaw α] in rad.

    Returns:
      (3, 3) rotation matrix `Rz(α) Ry(β) Rx(γ)`, mapping platform-frame vectors to the base frame.
    """
    cg, cb, ca = jnp.cos(angles)
    sg, sb, sa = jnp.sin(angles)
    return jnp.array(
        [
            [ca * cb, ca * sb * sg - sa * cg, ca * sb * cg + sa * sg],
            [sa * cb, sa * sb * sg + ca * cg, sa * sb * cg - ca * sg],
            [-sb, cb * sg, cb * cg],
        ]
    )


def matrix_to_euler_zyx(rotation: jax.Array) -> jax.Array:
    """ZYX Euler angles of a rotation matrix (inverse of `euler_zyx_to_matrix` for |β| < π/2).

    Args:
      rotation: (3, 3) rotation matrix.

    Returns:
      (3,) [roll γ, pitch β, yaw α] in rad.
    """
    roll = jnp.arctan2(rotation[2, 1], rotation[2, 2])
    pitch = jnp.arctan2(-rotation[2, 0], jnp.hypot(rotation[2, 1], rotation[2, 2]))
    yaw = jnp.arctan2(rotation[1, 0], rotation[0, 0])
    return jnp.stack([roll, pitch, yaw])


def rotate(rotation: jax.Array, vectors: jax.Array) -> jax.Array:
    """Rows of vectors (n, 3) rotated by rotation (3, 3): `(R v_k)_k`, at full precision."""
    return jnp.einsum("ij,nj->ni", rotation, vectors, precision=HIGHEST)


def skew(v: jax.Array) -> jax.Array:
    """(3, 3) cross-product matrix `S(v)` with `S(v) w = v × w`, for v (3,)."""
    return jnp.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]], dtype=v.dtype)


def vee(m: jax.Array) -> jax.Array:
    """(3,) vector of the skew-symmetric part of m (3, 3): the inverse of `skew`."""
    return 0.5 * jnp.stack([m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]])


def angular_velocity(angles: jax.Array, rates: jax.Array) -> jax.Array:
    """Angular velocity, in the base frame, of a body whose ZYX angles change at `rates`.

    Read off `Ṙ Rᵀ` (SPEC §3), with `Ṙ` exact by forward-mode autodiff.

    Args:
      angles: (3,) ZYX angles [γ, β, α] in rad.
      rates: (3,) their time derivatives in rad/s.

    Returns:
      (3,) ω in rad/s, base frame.
    """
    rotation, rotation_dot = jax.jvp(euler_zyx_to_matrix, (angles,), (rates,))
    return vee(jnp.matmul(rotation_dot, rotation.T, precision=HIGHEST))
