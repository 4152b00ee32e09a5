"""The hypervolume of a front against pymoo's, and its gradient against finite differences;
the round-off rule of a constant objective or a flat metric."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from numpy.testing import assert_allclose
from pymoo.indicators.hv import HV

from hexjax.moo.indicators import (
    dominated_volume,
    flat_value,
    hypervolume,
    is_constant,
    least_and_range,
    normalized_hypervolume,
)

jax.config.update("jax_enable_x64", True)


def _front(rng, k, m):
    """k points of the unit sphere's positive part: mutually non-dominated."""
    points = np.abs(rng.normal(size=(k, m)))
    return points / np.linalg.norm(points, axis=1, keepdims=True)


@pytest.mark.parametrize("m", [2, 3])
def test_hypervolume_matches_pymoo(m):
    rng = np.random.default_rng(m)
    reference = np.full(m, 1.1)
    for points in (rng.uniform(size=(40, m)), _front(rng, 60, m), rng.uniform(0, 1.3, (30, m))):
        assert_allclose(hypervolume(points, reference), HV(ref_point=reference)(points), rtol=1e-12)
    assert hypervolume(np.zeros((0, m)), reference) == 0.0


@pytest.mark.parametrize("m", [2, 3])
def test_gradient_of_the_dominated_volume_matches_central_differences(m):
    rng = np.random.default_rng(10 + m)
    points = np.vstack([_front(rng, 25, m), np.full((1, m), 1.2)])  # the last: beyond
    reference = np.full(m, 1.1)
    gradient = np.asarray(jax.grad(dominated_volume)(jnp.asarray(points), jnp.asarray(reference)))
    step = 1e-6
    numeric = np.zeros_like(points)
    for index in np.ndindex(points.shape):
        shift = np.zeros_like(points)
        shift[index] = step
        numeric[index] = (
            HV(ref_point=reference)(points + shift) - HV(ref_point=reference)(points - shift)
        ) / (2 * step)
    assert_allclose(gradient, numeric, atol=1e-7)
    assert np.all(gradient[:-1] < 0)  # every front point's improvement adds volume
    assert np.all(gradient[-1] == 0)


def test_normalized_hypervolume_ignores_units_and_keeps_its_bounds():
    front = np.random.default_rng(0).uniform(size=(30, 3))
    scaled = front * np.array([1e3, 1e-3, 7.0]) + 5.0
    assert_allclose(normalized_hypervolume(scaled), normalized_hypervolume(front), rtol=1e-12)
    assert 0 < normalized_hypervolume(front) <= 1.1**3
    assert normalized_hypervolume(np.zeros((0, 3))) == 0.0


def test_an_objective_constant_up_to_round_off_has_range_one():
    front = np.array([[1.0, 0.0, 1.7 + 2e-16, 5.0], [0.5, 0.0, 1.7, 5.0 + 1e-6]])
    lowest, spread = least_and_range(front)
    assert_allclose(lowest, [0.5, 0.0, 1.7, 5.0])
    assert_allclose(spread, [0.5, 1.0, 1.0, 1e-6], rtol=1e-9)  # a real 2e-7 trade-off is kept


def test_a_metric_flat_to_round_off_has_its_one_value_and_one_that_varies_none():
    # The RMSE of a gain grid on the nominal path: 3.4e-4 mm, varying by 1e-15 (ulps).
    rmse = 3.4e-4 + np.random.default_rng(0).uniform(-1e-15, 1e-15, 12)
    assert flat_value(rmse) == pytest.approx(3.4e-4, rel=1e-10)
    assert flat_value(np.append(rmse, np.nan)) is not None, "NaN cells are left out"
    assert flat_value(rmse * (1 + 1e-6 * np.arange(12))) is None, "a 1e-5 spread is structure"
    assert flat_value(np.array([0.3, 0.3029])) is None, "1 % is no round-off"
    assert flat_value(np.full(3, np.nan)) is None, "no finite value"
    assert flat_value(np.zeros(4)) == 0.0
    assert is_constant(np.array([[1.0, 2.0], [1.0 + 1e-12, 3.0]]), axis=0).tolist() == [True, False]
