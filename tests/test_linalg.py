"""`hexjax.mechanism.linalg` against LAPACK, and its derivatives against finite differences."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hexjax.mechanism.linalg import inverse_condition, singular_values, solve, spd_solve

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


@pytest.mark.parametrize("n", [1, 2, 3, 5])
def test_singular_values_of_other_sizes_match_lapack(n):
    """Odd sizes leave a column idle in each round of a sweep; every pair still meets once."""
    rng = np.random.default_rng(20 + n)
    a = rng.normal(size=(100, n, n)) * np.logspace(0, -4, n)[None, :, None]
    expected = np.linalg.svd(a, compute_uv=False)
    got = np.asarray(jax.jit(jax.vmap(singular_values))(jnp.asarray(a)))
    error = np.max(np.abs(got - expected) / expected[:, :1])
    assert error < VALUE_TOL, f"σ of {n}x{n} against LAPACK, relative to σ_max: {error:.1e}"


def _matrix_and_direction(seed: int) -> tuple[jax.Array, jax.Array]:
    rng = np.random.default_rng(seed)
    return tuple(jnp.asarray(rng.normal(size=(6, 6))) for _ in range(2))


def _central_difference(f, a: jax.Array, direction: jax.Array) -> jax.Array:
    return (f(a + FD_STEP * direction) - f(a - FD_STEP * direction)) / (2 * FD_STEP)


def test_singular_value_derivatives_match_finite_differences():
    a, direction = _matrix_and_direction(1)
    _, tangent = jax.jvp(singular_values, (a,), (direction,))
    numeric = _central_difference(singular_values, a, direction)
    np.testing.assert_allclose(tangent, numeric, rtol=0, atol=1e-8, err_msg="dσ forward mode")


def test_inverse_condition_matches_lapack_and_finite_differences():
    a = _matrices(2)
    sigma = np.linalg.svd(a, compute_uv=False)
    expected = sigma[:, -1] / sigma[:, 0]
    vmapped = jax.jit(jax.vmap(inverse_condition))(jnp.asarray(a))
    batch_last = jax.jit(inverse_condition)(jnp.asarray(np.moveaxis(a, 0, -1)))
    # Batch-last stacks under vmap, as the planner's (candidate, 6, 6, sample) Plücker matrices.
    stacks = np.moveaxis(a.reshape(3, 100, 6, 6), 1, -1)
    vmapped_stacks = jax.jit(jax.vmap(inverse_condition))(jnp.asarray(stacks)).reshape(-1)
    for name, got in (("vmapped", vmapped), ("batch last", batch_last), ("both", vmapped_stacks)):
        np.testing.assert_allclose(got, expected, rtol=0, atol=VALUE_TOL, err_msg=name)
    m, direction = _matrix_and_direction(3)
    numeric = _central_difference(inverse_condition, m, direction)
    _, tangent = jax.jvp(inverse_condition, (m,), (direction,))
    np.testing.assert_allclose(tangent, numeric, rtol=1e-6, err_msg="forward mode")
    grads = jax.jit(jax.vmap(jax.grad(inverse_condition)))(jnp.stack([m, direction]))
    reverse = jnp.vdot(grads[0], direction)
    np.testing.assert_allclose(reverse, numeric, rtol=1e-6, err_msg="reverse mode, vmapped")


@pytest.mark.parametrize("n", [1, 3, 6])
def test_solve_batch_last_matches_lapack(n):
    """Well-conditioned systems (identity plus a perturbation of norm < 1) and a graded one."""
    rng = np.random.default_rng(n)
    a = np.eye(n)[None] + 0.3 * rng.normal(size=(200, n, n)) / np.sqrt(n)
    a[0] = np.diag(np.logspace(0, -3, n))
    b = rng.normal(size=(200, n))
    expected = np.linalg.solve(a, b[..., None])[..., 0]
    got = jax.jit(solve)(jnp.asarray(np.moveaxis(a, 0, -1)), jnp.asarray(b.T))
    cond = np.linalg.cond(a)
    error = np.max(np.abs(np.asarray(got).T - expected), axis=1) / np.max(np.abs(expected), axis=1)
    assert np.all(error < 1e2 * cond**2 * np.finfo(float).eps), np.max(error / cond**2)


def test_solve_derivatives_match_lapacks():
    """`solve`'s written-out derivative `ẋ = a⁻¹ (ḃ − ȧ x)`, forward and reverse, against
    differentiating LAPACK's solve, for well-conditioned systems batch last."""
    rng = np.random.default_rng(20)
    a = np.eye(6)[None] + 0.3 * rng.normal(size=(30, 6, 6)) / np.sqrt(6)
    b, b_dot, x_bar = rng.normal(size=(3, 30, 6))
    a_dot = rng.normal(size=a.shape)
    batch_last = (jnp.asarray(np.moveaxis(a, 0, -1)), jnp.asarray(b.T))
    tangents = (jnp.asarray(np.moveaxis(a_dot, 0, -1)), jnp.asarray(b_dot.T))
    lapack = jax.vmap(jnp.linalg.solve)
    _, tangent = jax.jvp(solve, batch_last, tangents)
    _, want = jax.jvp(lapack, (a, b), (a_dot, b_dot))
    np.testing.assert_allclose(np.asarray(tangent).T, want, atol=1e-12, err_msg="forward")
    a_bar, b_bar = jax.vjp(solve, *batch_last)[1](jnp.asarray(x_bar.T))
    a_want, b_want = jax.vjp(lapack, a, b)[1](x_bar)
    np.testing.assert_allclose(np.moveaxis(np.asarray(a_bar), -1, 0), a_want, atol=1e-12)
    np.testing.assert_allclose(np.asarray(b_bar).T, b_want, atol=1e-12, err_msg="reverse, b")


@pytest.mark.parametrize("n", [1, 6])
def test_spd_solve_matches_lapack_batched_single_and_in_its_tangents(n):
    """SPD systems `B Bᵀ + δ I` of condition up to ~1e4: batch last, one system under vmap,
    and the forward-mode tangent `dx = a⁻¹ (db − da x)` against LAPACK's."""
    rng = np.random.default_rng(10 + n)
    root = rng.normal(size=(50, n, n))
    a = root @ np.swapaxes(root, 1, 2) + 1e-3 * n * np.eye(n)
    b = rng.normal(size=(50, n))
    expected = np.linalg.solve(a, b[..., None])[..., 0]
    scale = np.max(np.abs(expected), axis=1, keepdims=True)
    tol = 1e2 * np.linalg.cond(a)[:, None] * np.finfo(float).eps
    batched = jax.jit(spd_solve)(jnp.asarray(np.moveaxis(a, 0, -1)), jnp.asarray(b.T))
    assert np.all(np.abs(np.asarray(batched).T - expected) / scale < tol)
    single = jax.jit(jax.vmap(spd_solve))(jnp.asarray(a), jnp.asarray(b))
    assert np.all(np.abs(np.asarray(single) - expected) / scale < tol)
    da, db = rng.normal(size=(n, n)), rng.normal(size=n)
    da = da + da.T
    _, tangent = jax.jvp(spd_solve, (jnp.asarray(a[1]), jnp.asarray(b[1])), (da, db))
    want = np.linalg.solve(a[1], db - da @ expected[1])
    np.testing.assert_allclose(tangent, want, rtol=1e-8 * np.linalg.cond(a[1]), atol=0)
