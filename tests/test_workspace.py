"""Workspace: the single-axis scan against direct feasibility checks and the thesis's bounds."""

import json

import jax.numpy as jnp
import numpy as np
import pytest

from hexjax import cli
from hexjax.config import convert
from hexjax.mechanism import workspace
from tests.helpers import printed

from .helpers import default_config

# Thesis Chapter 3.1: x, y ±200 mm, z −50…+140 mm, roll/pitch/yaw ±15°.
THESIS_BOUNDS = np.array(
    [[-0.2, 0.2], [-0.2, 0.2], [-0.05, 0.14]] + [[-np.radians(15), np.radians(15)]] * 3
)
THESIS_TOLERANCE = 0.10  # relative, per bound


@pytest.fixture(scope="module")
def setup():
    config = default_config()
    return convert.geometry(config), convert.pose_limits(config)


@pytest.fixture(scope="module")
def scan(setup):
    return workspace.single_axis_bounds(*setup)


def test_default_config_reproduces_thesis_bounds(scan):
    ratio = scan.bounds / THESIS_BOUNDS
    for i, axis in enumerate(workspace.AXES):
        for side, name in enumerate(["lower", "upper"]):
            assert abs(ratio[i, side] - 1) <= THESIS_TOLERANCE, (
                f"{axis} {name} bound {scan.bounds[i, side]:.4f} vs thesis {THESIS_BOUNDS[i, side]}"
            )


def test_bounds_separate_feasible_from_infeasible(setup, scan):
    geom, limits = setup
    for i, axis in enumerate(workspace.AXES):
        for side in range(2):
            if scan.limited_by[i, side] < 0:
                continue
            inside, outside = np.zeros(6), np.zeros(6)
            inside[i] = 0.999 * scan.bounds[i, side]
            outside[i] = 1.001 * scan.bounds[i, side]
            assert bool(workspace.is_feasible(geom, limits, jnp.asarray(inside))), f"{axis} inside"
            margins = workspace.pose_margins(geom, limits, jnp.asarray(outside))
            assert not bool(workspace.is_feasible(geom, limits, jnp.asarray(outside))), axis
            limit = workspace.LIMIT_NAMES[scan.limited_by[i, side]]
            assert float(getattr(margins, limit)) <= 0, f"{axis}: the named limit ({limit}) fails"


def test_monte_carlo_fraction_of_a_box_inside_the_workspace_is_one(setup, scan):
    import jax

    geom, limits = setup
    small = 0.05 * scan.bounds
    estimate = workspace.feasible_volume(geom, limits, small, jax.random.PRNGKey(0), 4000, 2000)
    assert estimate.fraction == 1.0, "a small box around home is all feasible"
    np.testing.assert_allclose(
        estimate.volume,
        np.prod(small[:, 1] - small[:, 0]),
        rtol=1e-12,
        err_msg="volume of a wholly feasible box",
    )


def test_slices_are_nan_exactly_where_infeasible(setup, scan):
    geom, limits = setup
    extent = 1.3 * float(np.max(np.abs(scan.bounds[:2])))
    maps = workspace.slice_maps(geom, limits, (0, 1), ((-extent, extent),) * 2, n=31)
    assert np.isnan(maps.type1).any() and np.isfinite(maps.type1).any(), "slice crosses the edge"
    np.testing.assert_array_equal(np.isnan(maps.type1), np.isnan(maps.type2), "same mask")
    finite = maps.type2[np.isfinite(maps.type2)]
    assert np.all((finite > 0) & (finite <= 1)), "type II measure in (0, 1]"


def test_cli_workspace_writes_its_run_directory(tmp_path, scan):
    out = tmp_path / "ws"
    assert cli.main(["workspace", "--out", str(out), "--samples", "20000"]) == 0
    for name in ["config.yaml", "manifest.json", "summary.json", "slices.png"]:
        assert (out / name).is_file(), name
    summary = json.loads((out / "summary.json").read_text())
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "ok" and manifest["wall_s"] > 0, manifest
    x_lo, x_hi = summary["bounds"]["x_mm"]
    np.testing.assert_allclose([x_lo, x_hi], scan.bounds[0] * 1e3, rtol=1e-9, err_msg="x bounds")
    np.testing.assert_allclose(
        summary["bounds"]["yaw_deg"], np.degrees(scan.bounds[5]), rtol=1e-9, err_msg="yaw bounds"
    )
    assert 0 < summary["thesis_box_feasible_fraction"] <= 1, summary


def test_cli_reports_a_bad_config(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("geometry: {}\n")
    assert cli.main(["workspace", "--config", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "invalid config" in printed(capsys)
