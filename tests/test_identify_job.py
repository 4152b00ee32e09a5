"""`hexjax identify` end to end on a simulate run's own trajectory.csv, and its bad input.

The run is tiny (two windows of 10 steps, two iterations, two parameters): it checks the run
folder, not the fit's accuracy (`tests/test_identification.py` does).
"""

import json

import numpy as np
import pytest
import yaml

from hexjax import cli
from hexjax.config import case_on, convert, load_config, with_overlay
from hexjax.jobs import identify as identify_job

from .helpers import DEFAULT_CONFIG, printed

GOLDEN_RUN = DEFAULT_CONFIG.parents[1] / "tests" / "golden" / "simulate_trajectory.csv"
TINY = {
    "fit": ["torque_lag", "torque_bias"],
    "window_s": 0.01,
    "windows": 2,
    "iterations": 2,
}


@pytest.fixture(scope="module")
def tiny_config(tmp_path_factory):
    data = yaml.safe_load(DEFAULT_CONFIG.read_text())
    data["identify"] = TINY
    path = tmp_path_factory.mktemp("identify") / "tiny.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_identify_writes_an_overlay_that_simulate_takes(tmp_path, tiny_config, capsys):
    out = tmp_path / "run"
    status = cli.main(
        ["identify", str(GOLDEN_RUN), "--config", str(tiny_config), "--out", str(out)]
    )
    assert status == 0, printed(capsys)
    summary = json.loads((out / "summary.json").read_text())
    rows = {row["name"]: row for row in summary["estimates"]}
    assert set(rows) == {"torque_lag", "torque_bias"}
    identified = load_config(out / "identified.yaml")
    plant = identified.simulation.plant
    np.testing.assert_allclose(plant.torque_lag * 1e3, rows["torque_lag"]["estimate"], rtol=1e-9)
    np.testing.assert_allclose(plant.torque_bias, rows["torque_bias"]["estimate"], rtol=1e-9)
    assert "| torque_lag |" in (out / "report.md").read_text()
    assert (out / "fit.png").stat().st_size > 0
    assert json.loads((out / "manifest.json").read_text())["status"] == "ok"
    assert "torque_lag" in printed(capsys)


def test_a_held_out_recording_is_predicted_over_its_own_horizon(tmp_path, capsys):
    data = yaml.safe_load(DEFAULT_CONFIG.read_text())
    data["identify"] = TINY | {"held_out_window_s": 0.02}
    config = tmp_path / "tiny-held.yaml"
    config.write_text(yaml.safe_dump(data))
    short = tmp_path / "short.csv"  # 16 rows: two fit windows of 10 steps, no 20-step one
    short.write_text("\n".join(GOLDEN_RUN.read_text().splitlines()[:17]) + "\n")
    args = ["identify", str(GOLDEN_RUN), "--config", str(config), "--held-out"]
    assert cli.main([*args, str(short), "--out", str(tmp_path / "refused")]) == 2
    message = printed(capsys)
    assert f"recording {short}: 16 rows" in message, message
    assert "identify.held_out_window_s (20 steps + 1)" in message, message
    out = tmp_path / "run"
    assert cli.main([*args, str(GOLDEN_RUN), "--out", str(out)]) == 0, printed(capsys)
    held = json.loads((out / "summary.json").read_text())["held_out"]
    assert held["window_s"] == pytest.approx(0.02)
    assert 0 < held["identified_rms_deg"] and 0 < held["nominal_rms_deg"]
    assert "windows of 0.02 s" in (out / "report.md").read_text()


def test_a_recording_without_torques_is_refused_naming_the_column(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    lines = GOLDEN_RUN.read_text().splitlines()
    header = lines[0].split(",")
    keep = [i for i, name in enumerate(header) if name != "tau4"]
    bad.write_text("\n".join(",".join(line.split(",")[i] for i in keep) for line in lines[:50]))
    out = tmp_path / "run"
    assert cli.main(["identify", str(bad), "--out", str(out)]) == 2
    assert "missing column tau4" in printed(capsys)
    assert not out.exists(), "no run folder for a refused recording"


def test_a_bad_identify_section_is_refused_naming_the_field(tmp_path, capsys):
    data = yaml.safe_load(DEFAULT_CONFIG.read_text())
    data["identify"] = {"bounds": {"torque_lag_s": [0.0, 0.1]}}
    config = tmp_path / "bad.yaml"
    config.write_text(yaml.safe_dump(data))
    assert cli.main(["identify", str(GOLDEN_RUN), "--config", str(config)]) == 2
    message = printed(capsys)
    assert "torque_lag_s = [0, 0.1]" in message and "0 < lo < hi" in message, message


def test_an_exact_fits_overlay_simulates_the_recorded_plant():
    """`identified_overlay` of a config's own plant (`simulated_parameters`) makes both the
    model and the plant that plant (its mismatch folded into the model), with the same servo
    lag and bias and encoder offsets."""
    base = load_config(DEFAULT_CONFIG)
    case, _ = case_on(base, DEFAULT_CONFIG.parent / "cases" / "identify" / "train.yaml")
    overlay = identify_job.identified_overlay(base, identify_job.simulated_parameters(case))
    exact = with_overlay(base, overlay)
    recorded = convert.plant_model(case)
    for what, model in (("model", convert.model(exact)), ("plant", convert.plant_model(exact))):
        for name in ("platform_mass", "platform_com", "viscous_friction", "coulomb_friction"):
            np.testing.assert_allclose(
                getattr(model, name), getattr(recorded, name), rtol=1e-12, err_msg=f"{what} {name}"
            )
        # the flat plate's normal second moment, 0, floored at 1e-6 kg·m² (`nominal_parameters`)
        np.testing.assert_allclose(
            model.platform_inertia, recorded.platform_inertia, atol=2e-6, err_msg=f"{what} inertia"
        )
    for name in ("torque_lag", "torque_bias", "encoder_offset"):
        np.testing.assert_allclose(
            getattr(convert.scenario(exact), name),
            getattr(convert.scenario(case), name),
            rtol=1e-12,
            err_msg=name,
        )
