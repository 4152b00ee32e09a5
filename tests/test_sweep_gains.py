"""`hexjax sweep gains`: grid arguments, the figures of a run, those flat to round-off, a grid
cell against `hexjax simulate --controller-params`, and a resumed grid ending with the rows of
an uninterrupted one."""

import csv
import json
import socket
import subprocess
import sys

import jax.numpy as jnp
import numpy as np
import pytest
import yaml
from numpy.testing import assert_allclose, assert_array_equal

from hexjax import cli
from hexjax.control import closed_loop, tracking
from hexjax.errors import InputError
from hexjax.jobs import sweep, sweep_gains
from hexjax.mechanism.motion import Motion
from tests.helpers import ROOT, interrupted_sweep, printed

SHORT_CASE = ROOT / "tests" / "golden" / "case-short.yaml"
RTOL = 1e-9  # the vmapped grid against the lone run: the same arithmetic, other batching


def test_axis_arguments_give_their_values():
    axis = sweep.parse_axis("kp_rate=0.01:1:3:log", "--param")
    assert axis.name == "kp_rate" and axis.log
    assert_allclose(axis.values, [0.01, 0.1, 1.0], rtol=1e-14)
    assert_allclose(sweep.parse_axis("x_mm=-150:150:3", "--grid").values, [-150, 0, 150])
    cells = sweep.grid_values([sweep.Axis("a", (1.0, 2.0)), sweep.Axis("b", (3.0, 4.0, 5.0))])
    assert_array_equal(cells[:4], [[1, 3], [1, 4], [1, 5], [2, 3]], "the first axis slowest")


@pytest.mark.parametrize(
    "text",
    [
        "kp_rate",
        "kp_rate=1:2",
        "kp_rate=a:2:3",
        "kp_rate=1:2:0",
        "kp_rate=0:1:3:log",
        "=1:2:3",
        "kp_rate=1:2:3:lin",
        "kp_rate=1:2:1",
    ],
)
def test_malformed_axis_is_one_error_naming_the_argument(text):
    with pytest.raises(InputError, match="--param"):
        sweep.parse_axis(text, "--param")


@pytest.mark.parametrize(
    ("param", "named"),
    [
        ("no_such_gain=1:2:2", "no_such_gain"),
        ("kp_initial=1:2:2", "kp_initial"),  # a unit is needed in its key
        ("kp_rate=-1:1:2", "kp_rate"),  # below the field's range
        ("kp_rate=1:2", "--param"),
    ],
)
def test_bad_param_exits_2_naming_it(param, named, tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["sweep", "gains", "--case", str(SHORT_CASE), "--param", param, "--out", str(out)]
    assert cli.main(argv) == 2
    assert named in printed(capsys)
    assert not out.exists(), "no run directory for rejected input"


@pytest.mark.parametrize(
    ("options", "named"),
    [
        (["--coordinator", "localhost:1"], "--coordinator: give --processes"),
        (["--coordinator", "localhost:1", "--processes", "2"], "--process-id"),
        (["--processes", "2"], "--processes: only with --coordinator"),
        (["--process-id", "1"], "--process-id: only with --coordinator"),
        (["--coordinator", "localhost:1", "--processes", "2", "--process-id", "2"], "between 0"),
    ],
)
def test_a_run_over_processes_needs_all_three_options(options, named, tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["sweep", "gains", "--param", "kp_rate=0.1:1:2", "--out", str(out), *options]
    assert cli.main(argv) == 2
    assert named in printed(capsys)
    assert not out.exists(), "no run directory for rejected input"


def test_figures_cover_the_healthy_steps():
    rng = np.random.default_rng(0)
    n, dt, diverged_at = 50, 1e-3, 31
    pose, desired_pose, tau = (rng.normal(size=(n, 6)) * 0.01 for _ in range(3))
    trace = closed_loop.Trace(
        jnp.asarray(pose), *(jnp.zeros((n, 6)),) * 2, jnp.asarray(tau), *(jnp.zeros((n, 6)),) * 4
    )
    rollout = closed_loop.Rollout(trace, jnp.asarray(True), jnp.asarray(diverged_at))
    desired = Motion(jnp.arange(n) * dt, jnp.asarray(desired_pose), *(None,) * 6)
    got = tracking.figures(rollout, desired, dt)
    error = (pose - desired_pose)[:diverged_at]
    error[:, 3:] = np.angle(np.exp(1j * error[:, 3:]))
    error *= np.asarray(tracking.DISPLAY)
    assert_allclose(got.rmse, np.sqrt(np.mean(error**2, axis=0)), rtol=1e-12, err_msg="rmse")
    assert_allclose(got.max_error, np.max(np.abs(error), axis=0), rtol=1e-12)
    healthy_tau = tau[:diverged_at]
    chattering = np.sum(np.abs(np.diff(healthy_tau, axis=0))) / (diverged_at * dt)
    assert_allclose(got.chattering, chattering, rtol=1e-12, err_msg="chattering")
    assert_allclose(got.max_abs_torque, np.max(np.abs(healthy_tau)), rtol=1e-12)
    assert bool(got.diverged) and int(got.healthy_steps) == diverged_at


def test_a_figure_flat_to_round_off_over_the_grid_is_named_with_its_value():
    rng = np.random.default_rng(0)
    figures = {
        "worst_rmse_mm": 3.4e-4 * (1 + rng.uniform(-3e-12, 3e-12, 9)),  # round-off
        "max_error_mm": np.linspace(1.0, 1.01, 9),  # 1 %: structure
        "chattering": np.append(np.full(8, 4.6), np.nan),  # a cell without a figure
        "max_abs_torque_Nm": np.full(9, 2.0),
        "diverged": np.zeros(9, bool),
    }
    flat = sweep_gains.flat_figures(figures)
    assert list(flat) == ["worst_rmse_mm", "chattering", "max_abs_torque_Nm"]
    assert_allclose(list(flat.values()), [3.4e-4, 4.6, 2.0], rtol=1e-10)


def read_rows(path):
    with path.open() as file:
        return list(csv.DictReader(file))


@pytest.fixture(scope="module")
def grid_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("gains") / "run"
    argv = [
        "sweep",
        "gains",
        "--case",
        str(SHORT_CASE),
        "--param",
        "kp_rate=0.05:0.2:2",
        "--param",
        "switching_gain_N_m=0.5:2:2:log",
        "--chunk",
        "2",
        "--out",
        str(out),
    ]
    assert cli.main(argv) == 0
    return out


@pytest.mark.expensive  # compiling the vmapped 0.4 s closed loop takes minutes on 2 cores
@pytest.mark.timeout(900)
def test_grid_cell_equals_simulate_with_its_values(grid_run, tmp_path):
    rows = read_rows(grid_run / "gains.csv")
    assert [list(r)[:2] for r in rows[:1]] == [["kp_rate", "switching_gain_N_m"]], "columns"
    assert len(rows) == 4, "one row a cell, no padding"
    assert (grid_run / "gains.png").is_file()
    cell = rows[3]
    params = tmp_path / "cell.yaml"
    values = {name: float(cell[name]) for name in ("kp_rate", "switching_gain_N_m")}
    params.write_text(yaml.safe_dump({"control": values}))
    out = tmp_path / "sim"
    argv = ["simulate", "--case", str(SHORT_CASE), "--controller-params", str(params)]
    assert cli.main([*argv, "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    xyz = ("x_mm", "y_mm", "z_mm")
    expected = {
        "worst_rmse_mm": max(summary["rmse"][a] for a in xyz),
        "max_error_mm": max(summary["max_error"][a] for a in xyz),
        "chattering": summary["chattering"],
        "max_abs_torque_Nm": summary["max_abs_torque_Nm"],
    }
    for name, value in expected.items():
        assert_allclose(float(cell[name]), value, rtol=RTOL, err_msg=name)
    assert cell["diverged"] == str(summary["diverged"]).lower()


@pytest.mark.expensive  # shares the grid run above
@pytest.mark.timeout(900)
def test_resumed_grid_recomputes_only_missing_chunks(grid_run, tmp_path):
    copy = interrupted_sweep(grid_run, tmp_path / "run")
    kept = (copy / "chunks" / "00000.npz").stat().st_mtime_ns
    assert cli.main(["sweep", "gains", "--resume", str(copy)]) == 0
    assert (copy / "chunks" / "00000.npz").stat().st_mtime_ns == kept, "chunk 0 not recomputed"
    assert (copy / "gains.csv").read_text() == (grid_run / "gains.csv").read_text()


@pytest.mark.expensive  # each process compiles the vmapped closed loop anew
@pytest.mark.timeout(1200)
def test_two_processes_give_the_rows_of_one(grid_run, tmp_path):
    with socket.socket() as s:
        s.bind(("localhost", 0))
        coordinator = f"localhost:{s.getsockname()[1]}"
    argv = json.loads((grid_run / "manifest.json").read_text())["command"][1:]
    argv = argv[: argv.index("--out")]  # the grid run's arguments, less its folder
    workers = [
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "hexjax",
                *argv,
                "--out",
                str(tmp_path / f"process-{i}"),
                "--coordinator",
                coordinator,
                "--processes",
                "2",
                "--process-id",
                str(i),
            ],
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        for i in range(2)
    ]
    outputs = [w.communicate(timeout=1100)[0] for w in workers]
    assert [w.returncode for w in workers] == [0, 0], outputs
    for i in range(2):
        rows = (tmp_path / f"process-{i}" / "gains.csv").read_text()
        assert rows == (grid_run / "gains.csv").read_text(), f"process {i}"
