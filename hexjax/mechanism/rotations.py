"""Rotations in ZYX Euler angles (thesis Eq. 2-3), angular velocity, and 3-vector algebra.

Angles are ordered as in a pose, `[γ, β, α]`: roll about x, pitch about y, yaw about z,
with `R = Rz(α) Ry(β) Rx(γ)`. Every function is written **component-first**: the 3 components
of an angle set or a vector lie along the first axis (3 × 3 of a matrix along the first two),
and any further axes (legs, samples) trail, elementwise. A single vector is the case with no
trailing axes: angles (3,) give R (3, 3); angles (3, N) give R (3, 3, N).
"""

import jax
import jax.numpy as jnp
from jaxtyping import Array, ArrayLike, Float


def _aligned(*arrays: tuple[ArrayLike, int]) -> list[ArrayLike]:
    """Arrays of (array, number of leading component axes), with singleton axes inserted
    after their components so that all trailing parts have one rank: broadcasting the whole
    arrays then broadcasts their trailing parts as NumPy does, component by component."""
    rank = max(a.ndim - n for a, n in arrays)
    return [a.reshape(a.shape[:n] + (1,) * (rank - a.ndim + n) + a.shape[n:]) for a, n in arrays]


def dot(u: Float[ArrayLike, "3 ..."], v: Float[ArrayLike, "3 ..."]) -> Float[Array, "..."]:
    """(...) dot products of vectors u, v (3, ...), components along the first axis.

    A reduction rather than a sum of components: reverse mode transposes it to a broadcast,
    where sliced components would transpose to pads and sums (measured: the planner's
    gradient program compiles 22% faster with `dot` and `matvec` written so).
    """
    u, v = _aligned((u, 1), (v, 1))
    return jnp.sum(u * v, axis=0)


@jax.custom_jvp
def cross(u: Float[ArrayLike, "3 ..."], v: Float[ArrayLike, "3 ..."]) -> Float[Array, "3 ..."]:
    """(3, ...) cross products `u × v` of vectors (3, ...), components along the first axis.

    Its derivative is `[u]× dv − [v]× du` with the skew matrices built from the primal
    vectors (`jax.custom_jvp`): the tangents are never sliced by component, so reverse mode
    transposes two `matvec`s instead of six slices a product.
    """
    return jnp.stack(
        [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
    )


def _skew(w: ArrayLike) -> jax.Array:
    """(3, 3, ...) matrices [w]× of vectors w (3, ...): `[w]× x = w × x`."""
    zero = jnp.zeros_like(w[0])
    return jnp.stack(
        [
            jnp.stack([zero, -w[2], w[1]]),
            jnp.stack([w[2], zero, -w[0]]),
            jnp.stack([-w[1], w[0], zero]),
        ]
    )


@cross.defjvp
def _cross_jvp(primals, tangents):
    u, v = primals
    a, b, du, dv = _aligned((u, 1), (v, 1), *((t, 1) for t in tangents))
    return cross(u, v), matvec(_skew(a), dv) - matvec(_skew(b), du)


def matvec(m: Float[ArrayLike, "3 3 ..."], v: Float[ArrayLike, "3 ..."]) -> Float[Array, "3 ..."]:
    """(3, ...) products `m v` of matrices m (3, 3, ...) and vectors v (3, ...).

    Elementwise over the trailing axes, which broadcast (a (3, 3, 1, N) rotation against
    (3, 6, 1) vectors gives (3, 6, N)); no matmul, so no reduced accelerator precision.
    """
    m, v = _aligned((m, 2), (v, 1))
    return jnp.sum(m * v[None], axis=1)


def euler_zyx_to_matrix(angles: Float[ArrayLike, "3 ..."]) -> Float[Array, "3 3 ..."]:
    """Rotation matrices of ZYX Euler angles.

    Args:
      angles: (3, ...) [roll γ, pitch β, yaw α] in rad.

    Returns:
      (3, 3, ...) rotation matrices `Rz(α) Ry(β) Rx(γ)`, mapping platform-frame vectors to the
      base frame.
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


def matrix_to_euler_zyx(rotation: Float[ArrayLike, "3 3 ..."]) -> Float[Array, "3 ..."]:
    """ZYX Euler angles of a rotation matrix (inverse of `euler_zyx_to_matrix` for |β| < π/2).

    Args:
      rotation: (3, 3, ...) rotation matrices.

    Returns:
      (3, ...) [roll γ, pitch β, yaw α] in rad.
    """
    roll = jnp.arctan2(rotation[2, 1], rotation[2, 2])
    pitch = jnp.arctan2(-rotation[2, 0], jnp.hypot(rotation[2, 1], rotation[2, 2]))
    yaw = jnp.arctan2(rotation[1, 0], rotation[0, 0])
    return jnp.stack([roll, pitch, yaw])


def skew(v: Float[ArrayLike, "3"]) -> Float[Array, "3 3"]:
    """(3, 3) cross-product matrix `S(v)` with `S(v) w = v × w`, for v (3,)."""
    return jnp.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]], dtype=v.dtype)


def angular_velocity(
    angles: Float[ArrayLike, "3 ..."], rates: Float[ArrayLike, "3 ..."]
) -> Float[Array, "3 ..."]:
    """Angular velocity, in the base frame, of a body whose ZYX angles change at `rates`.

    The vector of `Ṙ Rᵀ` (SPEC §3) in closed form: `ω = α̇ ẑ + β̇ Rz ŷ + γ̇ Rz Ry x̂`
    (`tests/test_rotations.py` checks it against `Ṙ Rᵀ` by autodiff).

    Args:
      angles: (3, ...) ZYX angles [γ, β, α] in rad.
      rates: (3, ...) their time derivatives in rad/s.

    Returns:
      (3, ...) ω in rad/s, base frame.
    """
    _, pitch, yaw = angles
    roll_rate, pitch_rate, yaw_rate = rates
    cb, sb, ca, sa = jnp.cos(pitch), jnp.sin(pitch), jnp.cos(yaw), jnp.sin(yaw)
    return jnp.stack(
        [
            ca * cb * roll_rate - sa * pitch_rate,
            sa * cb * roll_rate + ca * pitch_rate,
            yaw_rate - sb * roll_rate,
        ]
    )
