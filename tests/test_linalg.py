"""`hexjax.linalg.singular_values` against LAPACK, and its derivative against finite differences."""

import jax
import jax.numpy as jnp
import numpy as np

from hexjax.linalg import singular_values

VALUE_TOL = 1e-13  # relative to σ_max
FD_STEP = 1e-6


def _matrices(seed: int) -> np.ndarray:
    """(300, 6, 6): Gaussian, graded (rows scaled over 8 decades), and rank 4."""
    rng = np.random.default_rng(seed)
    gaussian = rng.normal(size=(100, 6, 6))
    graded = rng.normal(size=(100, 6, 6)) * np.logspace(0, -8, 6)[None, :, None]
    low_rank = rng.normal(size=(100, 6, 4)) @ rng.normal(size=(100, 4, 6))
    return np.concatenate([gaussian, graded, low_rank])


def test_singular_values_match_lapack_batched_and_single():
    a = _matrices(0)
    expected = np.linalg.svd(a, compute_uv=False)
    batched = np.asarray(jax.jit(jax.vmap(singular_values))(jnp.asarray(a)))
    error = np.max(np.abs(batched - expected) / expected[:, :1])
    assert error < VALUE_TOL, f"vmapped σ against LAPACK, relative to σ_max: {error:.1e}"
    nested = jax.jit(jax.vmap(jax.vmap(singular_values)))(jnp.asarray(a.reshape(3, 100, 6, 6)))
    np.testing.assert_allclose(nested.reshape(-1, 6), batched, rtol=0, atol=1e-15, err_msg="nested")
    for i in (0, 150, 250):
        single = np.asarray(singular_values(jnp.asarray(a[i])))
        np.testing.assert_allclose(single, expected[i], rtol=0, atol=VALUE_TOL * expected[i, 0])
    assert np.all(np.diff(batched, axis=1) <= 0), "descending"


def test_singular_value_derivatives_match_finite_differences():
    rng = np.random.default_rng(1)
    a, direction = (jnp.asarray(rng.normal(size=(6, 6))) for _ in range(2))
    _, tangent = jax.jvp(singular_values, (a,), (direction,))
    numeric = (
        singular_values(a + FD_STEP * direction) - singular_values(a - FD_STEP * direction)
    ) / (2 * FD_STEP)
    np.testing.assert_allclose(tangent, numeric, rtol=0, atol=1e-8, err_msg="dσ forward mode")
    ratio = lambda m: singular_values(m)[-1] / singular_values(m)[0]
    grads = jax.jit(jax.vmap(jax.grad(ratio)))(jnp.stack([a, direction]))
    numeric = (ratio(a + FD_STEP * direction) - ratio(a - FD_STEP * direction)) / (2 * FD_STEP)
    np.testing.assert_allclose(
        jnp.vdot(grads[0], direction), numeric, rtol=1e-6, err_msg="d(σmin/σmax) reverse mode"
    )
