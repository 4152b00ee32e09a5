"""Figures' geometry: the region a 2-D front dominates, against a brute-force test."""

import numpy as np
from matplotlib.path import Path

from hexjax import plots


def test_dominated_staircase_is_the_union_of_the_quadrants():
    rng = np.random.default_rng(0)
    points = rng.uniform(0, 1, (40, 2))
    points[:, 1] = 1 / (1 + 4 * points[:, 0]) + 0.3 * points[:, 1]  # a front and its hinterland
    corner = points.max(axis=0) + 0.1
    outline = Path(plots.dominated_staircase(points, corner))
    probes = rng.uniform(points.min(axis=0) - 0.1, corner, (4000, 2))
    dominated = np.any(np.all(probes[:, None] >= points[None], axis=-1), axis=1)
    inside = outline.contains_points(probes)
    # Probes on an edge may fall either way; none of these is (continuous draws).
    assert np.array_equal(inside, dominated), f"{np.sum(inside != dominated)} probes disagree"
    assert 0.2 < dominated.mean() < 0.9, "the probes span both sides"
