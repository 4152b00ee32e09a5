"""Rotations and 3-vector algebra, component-first, against SciPy, NumPy and autodiff."""

import jax
import jax.numpy as jnp
import numpy as np
from scipy.spatial.transform import Rotation

from hexjax.mechanism.rotations import (
    angular_velocity,
    cross,
    dot,
    euler_zyx_to_matrix,
    matrix_to_euler_zyx,
    matvec,
)

RNG = np.random.default_rng(7)
ANGLES = RNG.uniform(-1.2, 1.2, (3, 50))  # |pitch| < π/2
RATES = RNG.normal(size=(3, 50))


def test_matrix_is_scipy_intrinsic_zyx_for_a_batch_and_one_set():
    expected = Rotation.from_euler("ZYX", ANGLES[::-1].T).as_matrix()  # (50, 3, 3)
    batch = euler_zyx_to_matrix(jnp.asarray(ANGLES))
    np.testing.assert_allclose(np.moveaxis(batch, -1, 0), expected, atol=1e-15)
    np.testing.assert_allclose(euler_zyx_to_matrix(jnp.asarray(ANGLES[:, 0])), expected[0])
    np.testing.assert_allclose(matrix_to_euler_zyx(batch), ANGLES, atol=1e-14)


def test_angular_velocity_is_that_of_rdot_rt():
    """The closed form against `Ṙ Rᵀ = S(ω)` with `Ṙ` by forward-mode autodiff, per set."""

    def reference(angles, rates):
        rotation, rotation_dot = jax.jvp(euler_zyx_to_matrix, (angles,), (rates,))
        spin = rotation_dot @ rotation.T
        np.testing.assert_allclose(spin, -spin.T, atol=1e-14, err_msg="skew-symmetric")
        return jnp.array([spin[2, 1], spin[0, 2], spin[1, 0]])

    expected = np.stack([reference(*x) for x in zip(ANGLES.T, RATES.T, strict=True)], -1)
    batch = angular_velocity(jnp.asarray(ANGLES), jnp.asarray(RATES))
    np.testing.assert_allclose(batch, expected, atol=1e-14)
    one = angular_velocity(jnp.asarray(ANGLES[:, 0]), jnp.asarray(RATES[:, 0]))
    np.testing.assert_allclose(one, expected[:, 0], atol=1e-14)


def test_vector_algebra_broadcasts_over_trailing_axes():
    u, v = RNG.normal(size=(3, 6, 5)), RNG.normal(size=(3, 1, 5))
    m = RNG.normal(size=(3, 3, 1, 5))
    np.testing.assert_allclose(dot(u, v), np.einsum("ilk,ilk->lk", u, v + 0 * u))
    np.testing.assert_allclose(cross(u, v), np.cross(u, v, axis=0))
    np.testing.assert_allclose(matvec(m, u), np.einsum("ijk,jlk->ilk", m[:, :, 0], u))
    np.testing.assert_allclose(matvec(m[..., 0, 0], u[:, 0, 0]), m[..., 0, 0] @ u[:, 0, 0])


def test_trailing_parts_of_other_ranks_broadcast_as_numpy_does():
    """One vector against a batch, a batch of matrices against one vector: the trailing parts
    broadcast from the right, as each component's product would."""
    u, v = RNG.normal(size=3), RNG.normal(size=(3, 4, 3))  # 3 trailing: no lucky alignment
    m = RNG.normal(size=(3, 3, 4, 3))
    np.testing.assert_allclose(dot(u, v), np.einsum("i,ilk->lk", u, v))
    np.testing.assert_allclose(cross(u, v), np.cross(u[:, None, None], v, axis=0))
    np.testing.assert_allclose(matvec(m, u), np.einsum("ijlk,j->ilk", m, u))


def test_cross_derivatives_match_autodiff_of_its_components():
    """The custom JVP `[u]× dv − [v]× du` against forward and reverse mode of the plain
    component formula, with broadcasting operands."""

    def plain(u, v):
        return jnp.stack(
            [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
        )

    u, v = jnp.asarray(RNG.normal(size=(3, 6, 1))), jnp.asarray(RNG.normal(size=(3, 1, 5)))
    du, dv = jnp.asarray(RNG.normal(size=u.shape)), jnp.asarray(RNG.normal(size=v.shape))
    for fn in (cross, plain):
        assert fn(u, v).shape == (3, 6, 5)
    _, expected = jax.jvp(plain, (u, v), (du, dv))
    _, tangent = jax.jvp(cross, (u, v), (du, dv))
    np.testing.assert_allclose(tangent, expected, rtol=1e-13, atol=1e-14)
    cotangent = jnp.asarray(RNG.normal(size=(3, 6, 5)))
    for got, want in zip(
        jax.vjp(cross, u, v)[1](cotangent), jax.vjp(plain, u, v)[1](cotangent), strict=True
    ):
        np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-14)
    one, many = jnp.asarray(RNG.normal(size=3)), jnp.asarray(RNG.normal(size=(3, 4)))
    grad = jax.grad(lambda a: jnp.sum(cross(a, many) ** 2))(one)
    want = jax.grad(lambda a: jnp.sum(plain(a[:, None], many) ** 2))(one)
    np.testing.assert_allclose(grad, want, rtol=1e-13)
