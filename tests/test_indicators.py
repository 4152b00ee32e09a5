"""The hypervolume of a front against pymoo's."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pymoo.indicators.hv import HV

from hexjax.indicators import hypervolume, normalized_hypervolume


@pytest.mark.parametrize("m", [2, 3])
def test_hypervolume_matches_pymoo(m):
    points = np.random.default_rng(m).uniform(size=(40, m))
    reference = np.full(m, 1.1)
    assert_allclose(hypervolume(points, reference), HV(ref_point=reference)(points), rtol=1e-12)


def test_normalized_hypervolume_ignores_units_and_keeps_its_bounds():
    front = np.random.default_rng(0).uniform(size=(30, 3))
    scaled = front * np.array([1e3, 1e-3, 7.0]) + 5.0
    assert_allclose(normalized_hypervolume(scaled), normalized_hypervolume(front), rtol=1e-12)
    assert 0 < normalized_hypervolume(front) <= 1.1**3
    assert normalized_hypervolume(np.zeros((0, 3))) == 0.0
