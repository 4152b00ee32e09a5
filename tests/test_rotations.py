"""Rotations and 3-vector algebra, component-first, against SciPy, NumPy and autodiff."""

import jax
import jax.numpy as jnp
import numpy as np
from scipy.spatial.transform import Rotation

from hexjax.rotations import (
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
