"""The simulate job: cases, overrides, reference files, the reach check, the CLI run."""

import json
import os

import numpy as np
import pytest

from hexjax.control.reference import MULTISINE_BAND
from hexjax.errors import ConfigError, InputError, UnreachablePoseError
from hexjax.jobs import simulate as simulate_job
from hexjax.jobs import simulate_report as report

from .helpers import DEFAULT_CONFIG, ROOT, printed, thesis_path

CASES = ROOT / "configs" / "cases"
MASS_FACTOR = 5.0  # case 2


def test_cases_load_and_case4_needs_planner_output(tmp_path, monkeypatch):
    names = [name for _, names, _ in report.CASE_TABLES for name in names]
    assert len(names) == 8, "eight cases"
    monkeypatch.chdir(tmp_path)  # no runs/plan/ here
    cases = {
        name: simulate_job.configure(DEFAULT_CONFIG, case=CASES / f"{name}.yaml")
        for name in names
        if not name.startswith("case4")
    }
    assert cases["case2-5mp"][0].simulation.plant.platform_mass_scale == MASS_FACTOR, "5 Mp"
    assert cases["case3-smc"][0].control.controller == "smc", "case 3 SMC"
    for name in ("case4", "case4-dist"):  # refused as configured: before any run folder
        with pytest.raises(InputError, match="hexjax plan"):
            simulate_job.configure(DEFAULT_CONFIG, case=CASES / f"{name}.yaml")
    with pytest.raises(ConfigError):
        simulate_job.configure(DEFAULT_CONFIG, controller_params=tmp_path / "missing.yaml")


def test_unreachable_path_is_an_error_at_the_edge(config):
    with pytest.raises(UnreachablePoseError, match="leaves the reachable workspace at t ="):
        thesis_path(config, scale=10.0, duration=1.0)


def test_reference_csv_round_trip(config, tmp_path):
    """A CSV of the thesis path gives the thesis path's reference (spline of 1 kHz samples)."""
    desired = thesis_path(config, 0.5, duration=2.0)
    rows = np.column_stack([desired.t, desired.pose])
    path = tmp_path / "path.csv"
    np.savetxt(path, rows, delimiter=",", header="t,x,y,z,roll,pitch,yaw", comments="")
    cfg, _ = simulate_job.configure(DEFAULT_CONFIG, reference_csv=path)
    cfg = cfg.model_copy(update={"simulation": cfg.simulation.model_copy(update={"duration": 2.0})})
    again = simulate_job.build_reference(cfg)
    np.testing.assert_allclose(again.q, desired.q, atol=1e-9, err_msg="q_d from CSV")
    np.testing.assert_allclose(again.q_dot, desired.q_dot, atol=1e-5, err_msg="q̇_d from CSV")


def multisine(config, duration, **simulation):
    """The desired motion of the config's multi-sine (seed 3) over duration s, `simulation` set."""
    update = dict(reference="multisine", multisine_seed=3, duration=duration, **simulation)
    sim = config.simulation.model_copy(update=update)
    return simulate_job.build_reference(config.model_copy(update={"simulation": sim}))


def test_a_k_times_wider_multisine_band_runs_the_path_k_times_faster(config):
    assert config.simulation.multisine_band == MULTISINE_BAND, "the default band"
    k = 4
    slow = multisine(config, duration=2.0)
    fast = multisine(config, duration=0.5, multisine_band=tuple(k * f for f in MULTISINE_BAND))
    n = fast.t.shape[0]
    np.testing.assert_allclose(fast.pose, slow.pose[::k][:n], atol=1e-12, err_msg="X(k t)")
    np.testing.assert_allclose(fast.pose_dot, k * slow.pose_dot[::k][:n], atol=1e-10, err_msg="k Ẋ")


@pytest.mark.timeout(240)
def test_cli_simulate_writes_the_run(tmp_path):
    from hexjax import cli

    case = tmp_path / "short.yaml"
    # 0.4 s as the golden run's case (tests/golden/case-short.yaml): one closed-loop program,
    # compiled once into the compilation cache, serves the simulate runs of the suite.
    case.write_text(f"base: {DEFAULT_CONFIG}\ntitle: short\nsimulation:\n  duration_s: 0.4\n")
    params = tmp_path / "params.yaml"
    params.write_text("control:\n  kp_initial_N_m_rad: 7\n")
    out = tmp_path / "run"
    argv = ["simulate", "--case", str(case), "--controller-params", str(params), "--out", str(out)]
    assert cli.main(argv) == 0, "hexjax simulate exit status"
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["rmse"]) == set(report.AXIS_KEYS), "summary axes"
    assert summary["diverged"] is False, "short nominal run"
    rows = np.genfromtxt(out / "trajectory.csv", delimiter=",", names=True)
    assert len(rows) == 400 and rows["kp1"][0] == 7.0, "trajectory.csv rows and K_p(0) override"
    assert (out / "manifest.json").exists() and (out / "config.yaml").exists(), "run directory"


def test_cli_all_exits_3_on_a_diverged_case_and_says_why_cases_did_not_run(
    tmp_path, monkeypatch, capsys
):
    from hexjax import cli

    monkeypatch.setenv("XLA_FLAGS", os.environ.get("XLA_FLAGS", ""))
    why = "reference runs/plan/trajectory.csv does not exist"
    ran = {
        "case1": {"diverged": True, "diverged_at_s": 0.25},
        "case2": {"diverged": False, "diverged_at_s": None},
    }
    monkeypatch.setattr(simulate_job, "run_cases", lambda *a, **k: (ran, {"case4": why}))
    capsys.readouterr()
    assert cli.main(["simulate", "--all", "--out", str(tmp_path / "run")]) == 3
    said = printed(capsys)
    assert f"case4 did not run: {why}" in said, said
    assert "case1 diverged at 0.250 s" in said and "case2 diverged" not in said, said
    ran["case1"] = ran["case2"]
    assert cli.main(["simulate", "--all", "--out", str(tmp_path / "bounded")]) == 0


def test_cli_all_passes_reference_and_controller_params_to_the_cases(tmp_path, monkeypatch, capsys):
    from hexjax import cli

    monkeypatch.setenv("XLA_FLAGS", os.environ.get("XLA_FLAGS", ""))
    configs = []

    def recorded(config, seed=0):
        configs.append(config)
        raise InputError("not run in this test")

    monkeypatch.setattr(simulate_job, "run_config", recorded)
    path = tmp_path / "path.csv"
    path.write_text("t,x,y,z,roll,pitch,yaw\n0,0,0,0,0,0,0\n0.5,0.001,0,0,0,0,0\n")
    params = tmp_path / "params.yaml"
    params.write_text("control:\n  kp_initial_N_m_rad: 7\n")
    argv = ["simulate", "--all", "--reference", str(path), "--controller-params", str(params)]
    assert cli.main([*argv, "--out", str(tmp_path / "run")]) == 0
    names = [name for _, names, _ in report.CASE_TABLES for name in names]
    cases = dict(zip(names, configs, strict=True))
    for name, config in cases.items():
        assert np.all(config.control.kp_initial == 7.0), f"{name}: the controller params"
        planned = name.startswith("case4")
        assert (config.simulation.reference == str(path)) == planned, f"{name}: its path"

    params.write_text("control: {kp_initial_N_m_rad: -1}\n")
    capsys.readouterr()
    assert cli.main([*argv, "--out", str(tmp_path / "bad")]) == 2, "bad params: bad input"
    assert "kp_initial" in printed(capsys)
    assert not (tmp_path / "bad").exists(), "before the run"
