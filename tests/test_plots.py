"""Figures' geometry: the region a 2-D front dominates, against a brute-force test; the sweeps'
maps: cells centred on their values, the cells on the decision box marked, flat quantities."""

import numpy as np
from matplotlib.path import Path
from numpy.testing import assert_array_equal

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


def _captured(monkeypatch):
    """The figures `sweep_plots` saves, kept open instead of written."""
    figures = []
    monkeypatch.setattr(sweep_plots, "save_figure", lambda fig, path: figures.append(fig) or path)
    return figures


def test_fastest_map_marks_the_cells_on_the_decision_box_and_states_its_spread(
    monkeypatch, tmp_path
):
    figures = _captured(monkeypatch)
    x, y = np.array([-100.0, 0.0, 100.0]), np.array([-50.0, 50.0])
    time = np.array([0.3, 0.3, 0.3029, np.nan, 0.3, 0.3059])  # x slowest
    at_floor = np.array([True, True, False, False, True, False])
    at_lower = at_floor | np.array([False, False, True, False, False, True])
    args = ([x, y], ["x_mm", "y_mm"], time, tmp_path / "f.png")
    sweep_plots.fastest_time_map(*args, at_lower=at_lower, at_floor=at_floor, interval_lower=0.05)
    ax, bar = figures[0].axes
    some, every = ax.lines
    cx, cy = np.meshgrid(x, y, indexing="ij")
    for line, cells in ((some, at_lower & ~at_floor), (every, at_floor)):
        assert_array_equal(line.get_xdata(), cx.ravel()[cells], "marked cells' x")
        assert_array_equal(line.get_ydata(), cy.ravel()[cells], "marked cells' y")
    # The box's least time (0.3 s) is off the scale: it spans the two others.
    assert "0.3029 to 0.3059" in bar.get_ylabel() and "0.981 %" in bar.get_ylabel(), "the spread"
    assert (ax.collections[0].norm.vmin, ax.collections[0].norm.vmax) == (0.3029, 0.3059)
    assert [t.get_text() for t in figures[0].legends[0].get_texts()] == [
        "a Δt at its lower bound, 0.05 s",
        "every Δt at its lower bound, 0.05 s (off the colour scale)",
    ]

    sweep_plots.fastest_time_map(
        [x],
        ["x_mm"],
        time[:3],
        tmp_path / "g.png",
        at_lower=at_lower[:3],
        at_floor=at_floor[:3],
        interval_lower=0.05,
    )  # one axis: a curve, the marks on it
    (curve, some, every) = figures[1].axes[0].lines
    assert_array_equal(every.get_xdata(), x[:2], "every interval on the bound")
    assert_array_equal(some.get_ydata(), [0.3029], "marked on the curve")
    assert_array_equal(curve.get_ydata(), time[:3], "the times")


def test_a_flat_quantity_is_drawn_in_one_colour_titled_with_its_value(monkeypatch, tmp_path):
    figures = _captured(monkeypatch)
    u, v = np.linspace(0.1, 1, 3), np.linspace(1, 2, 2)
    rmse = 3.4e-4 + 1e-15 * np.arange(6)  # round-off
    chattering = np.linspace(4.0, 5.0, 6)
    panels = {"rmse": rmse, "chattering": chattering}
    sweep_plots.gain_maps(
        [u, v],
        ["a", "b"],
        [False, False],
        panels,
        np.zeros(6, bool),
        {"thesis": (0.5, 1.5)},
        tmp_path / "g.png",
        flat={"rmse": 3.4e-4},
    )
    flat_ax, varied_ax, bar = figures[0].axes  # one colour bar: the varying panel's
    assert "flat: 0.00034" in flat_ax.get_title()
    assert np.ptp(flat_ax.collections[0].get_array()) == 0, "drawn at its one value"
    assert "flat" not in varied_ax.get_title() and "4 to 5" in bar.get_ylabel()

    sweep_plots.fastest_time_map(
        [u],
        ["x_mm"],
        np.full(3, 0.3),
        tmp_path / "f.png",
        at_lower=np.zeros(3, bool),
        at_floor=np.zeros(3, bool),
        interval_lower=0.05,
        flat=0.3,
    )
    ax = figures[1].axes[0]
    assert "flat: 0.3" in ax.get_title() and not figures[1].legends, "nothing on the box"
