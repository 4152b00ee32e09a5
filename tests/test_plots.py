"""Figures' geometry: the region a 2-D front dominates, against a brute-force test."""

import numpy as np
from matplotlib.path import Path

from hexjax.viz import plots, sweep_plots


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


def test_gain_maps_centres_log_cells_on_their_values(monkeypatch, tmp_path):
    figures = []
    monkeypatch.setattr(sweep_plots, "save_figure", lambda fig, path: figures.append(fig) or path)
    u, v = np.geomspace(0.01, 10, 4), np.linspace(1, 3, 3)
    values = np.arange(12.0) + 1
    sweep_plots.gain_maps(
        [u, v],
        ["a", "b"],
        [True, False],
        {"f": values},
        np.zeros(12, bool),
        {"mark": (0.1, 2)},
        tmp_path / "g.png",
    )
    (mesh,) = figures[0].axes[0].collections
    corners = mesh.get_coordinates()  # (len(v) + 1, len(u) + 1, 2)
    x, y = corners[0, :, 0], corners[:, 0, 1]
    assert np.allclose(x[1:-1], np.sqrt(u[1:] * u[:-1]))  # geometric midpoints
    assert np.allclose(np.sqrt(x[1:] * x[:-1]), u)  # each column centred on its value in log
    assert np.allclose((y[1:] + y[:-1]) / 2, v)
    assert np.allclose(y, [0.5, 1.5, 2.5, 3.5])
    assert np.array_equal(mesh.get_array().reshape(3, 4), values.reshape(4, 3).T)


def test_ratio_scatter_splits_the_plants_by_domination(monkeypatch, tmp_path):
    from hexjax.viz import robustness

    figures = []
    monkeypatch.setattr(robustness.plt, "close", figures.append)
    ratios = np.array([[2.0, 0.9], [3.0, 1.06], [0.8, 0.5], [1.5, 1.05], [0.9, 2.0]])
    path = robustness.ratio_scatter(ratios, 0.05, tmp_path / "r.png")
    assert path.stat().st_size > 0
    dominated, rest = figures[0].axes[0].collections[:2]
    # (chattering, RMSE) of each: dominated where RMSE ratio > 1 and chattering ≤ 1.05
    assert np.array_equal(dominated.get_offsets(), [[0.9, 2.0], [1.05, 1.5]])
    assert np.array_equal(rest.get_offsets(), [[1.06, 3.0], [0.5, 0.8], [2.0, 0.9]])
    assert "40 %" in figures[0].axes[0].get_title()
