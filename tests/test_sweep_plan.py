"""`hexjax sweep plan`: bad inputs, unreachable rows, a batched problem against a lone plan, the
same rows on 1 and 8 devices, and a resumed sweep ending with the rows of an uninterrupted one.

The batched MOPSO itself (a problem's front independent of its batch and of the device count)
is checked cheaply on a benchmark problem; the planner's own sweep is `expensive`."""

import csv
import json
import os
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from hexjax import cli
from hexjax.moo import mopso
from tests.helpers import (
    DEFAULT_CONFIG,
    ROOT,
    TINY_BUDGET,
    interrupted_sweep,
    planner_config,
    printed,
)
from tests.subprocesses import default_emitter_flags, on_default_emitters

TINY_PLANNER = TINY_BUDGET | dict(batch_problems=4)
HEADER = "x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg"
TARGETS = [[-50, 50, -20, -4, -6, -5], [0, 0, 5000, 0, 0, 0], [30, 0, 10, 0, 0, 2]]
PICK_RTOL = 1e-9


@pytest.fixture(scope="module")
def tiny_config(tmp_path_factory):
    return planner_config(tmp_path_factory.mktemp("config") / "tiny.yaml", **TINY_PLANNER)


def write_targets(path, rows, header=HEADER):
    path.write_text("\n".join([header, *(",".join(map(str, r)) for r in rows)]) + "\n")
    return path


def read_rows(path):
    with path.open() as file:
        return list(csv.DictReader(file))


def sweep(config, out, *args):
    return cli.main(["sweep", "plan", "--config", str(config), "--out", str(out), *args])


@pytest.mark.parametrize(
    ("header", "rows", "named"),
    [
        ("x_mm,y_mm,z_mm,roll_deg,pitch_deg", [[0, 0, 0, 0, 0]], "yaw_deg"),
        (HEADER + ",speed", [[0, 0, 0, 0, 0, 0, 1]], "speed"),
        (HEADER, [[0, 0, "abc", 0, 0, 0]], "line 2, column z_mm"),
        (HEADER, [[0, 0, "nan", 0, 0, 0]], "column z_mm"),
        (HEADER, [], "no targets"),
    ],
)
def test_malformed_targets_exit_2_naming_the_column(header, rows, named, tmp_path, capsys):
    targets = write_targets(tmp_path / "t.csv", rows, header)
    assert sweep(DEFAULT_CONFIG, tmp_path / "run", "--targets", str(targets)) == 2
    assert named in printed(capsys)
    assert not (tmp_path / "run").exists(), "no run directory for rejected input"


@pytest.mark.parametrize(
    ("args", "named"),
    [
        (["--grid", "speed=0:1:3"], "--grid speed"),
        (["--grid", "x_mm=0:1"], "--grid"),
        (["--vary", "inertia.platform_mass_kg=-1:2:3"], "platform_mass_kg"),
        (["--vary", "inertia.no_such_key=1:2:3"], "no_such_key"),
        (["--vary", "platform_mass_kg=1:2:3"], "section.key"),
        (["--vary", "planner.n_particles=10:20:2"], "--vary planner.n_particles"),
        ([], "one of --targets"),
    ],
)
def test_malformed_grid_or_vary_exits_2_naming_it(args, named, tmp_path, capsys):
    assert sweep(DEFAULT_CONFIG, tmp_path / "run", *args) == 2
    assert named in printed(capsys)


def test_unreachable_targets_are_rows_not_a_crash(tiny_config, tmp_path):
    targets = write_targets(tmp_path / "t.csv", [[0, 0, 5000, 0, 0, 0], [900, 0, 0, 0, 0, 0]])
    out = tmp_path / "run"
    assert sweep(tiny_config, out, "--targets", str(targets), "--seeds", "2") == 0
    rows = read_rows(out / "sweep.csv")
    assert [(r["z_mm"], r["seed"]) for r in rows[:2]] == [("5000.0", "0"), ("5000.0", "1")]
    assert len(rows) == 4, "targets × seeds"
    for row in rows:
        assert row["status"].startswith("unreachable") and "leg 1 (margin" in row["status"]
        assert row["feasible"] == "false" and row["time_s"] == ""
        assert row["pick_intervals_at_lower"] == "", "no pick, no count"
    bounds = json.loads((out / "summary.json").read_text())["decision_bounds"]
    assert bounds["with_members_at_interval_lower"] == 0, "a padded front is on no bound"
    seconds = json.loads((out / "summary.json").read_text())["seconds"]
    assert set(seconds) == {"search", "check", "polish", "pick", "files", "wall"}
    assert seconds["search"] == seconds["check"] == seconds["pick"] == 0.0, "nothing planned"
    assert 0 < seconds["files"] <= seconds["wall"]


def test_a_varied_model_that_cannot_reach_home_is_a_row_not_a_crash(tiny_config, tmp_path):
    out = tmp_path / "run"
    assert sweep(tiny_config, out, "--vary", "geometry.rod_length_mm=100:200:2") == 0
    rows = read_rows(out / "sweep.csv")
    assert [row["geometry.rod_length_mm"] for row in rows] == ["100.0", "200.0"]
    for row in rows:
        assert row["status"].startswith("unreachable: geometry: the rods cannot reach the home")
        assert "leg 1 margin" in row["status"] and row["feasible"] == "false"


def _stack(*problems):
    return jax.tree.map(lambda *a: jnp.stack(a), *problems)


def _shifted_spheres(data, x):
    """Two objectives with their optima at ``data`` and ``1 - data``; one constraint."""
    f = jnp.stack([jnp.sum((x - data) ** 2), jnp.sum((x - 1 + data) ** 2)])
    return f, jnp.maximum(x[0] - 0.9, 0.0)


def _problem(centre, n_devices=1):
    bounds = jnp.zeros(4), jnp.ones(4)
    return mopso.Problem(_shifted_spheres, *bounds, data=jnp.asarray(centre), n_devices=n_devices)


def _keys(*seeds):
    return jnp.stack([jax.random.key_data(jax.random.key(s)) for s in seeds])


@on_default_emitters
def test_a_problem_in_a_batch_runs_as_it_does_alone():
    problems = [_problem(0.2), _problem(0.7)]
    batch = mopso.run_batch(_stack(*problems), _keys(3, 4), 16, 8, 6, chunk=3)
    for problem, seed, result in zip(problems, (3, 4), batch, strict=True):
        alone = mopso.run(problem, jax.random.key(seed), 16, 8, 6, chunk=3)
        for name in ("X", "F", "CV"):
            assert_array_equal(getattr(result, name), getattr(alone, name), err_msg=name)
    assert not np.array_equal(batch[0].F, batch[1].F), "each lane its own data"
    with_placeholder = mopso.run_batch(
        _stack(*problems), _keys(3, 4), 16, 8, 6, live=[True, False], chunk=3
    )
    assert with_placeholder[1].evaluations == 0, "a placeholder is never evaluated"
    assert_array_equal(with_placeholder[0].F, batch[0].F, "a placeholder changes nothing")


@on_default_emitters
def test_a_batch_gives_the_same_fronts_on_one_and_two_devices():
    fronts = [
        mopso.run_batch(_stack(_problem(0.2, n), _problem(0.6, n)), _keys(0, 1), 16, 8, 6, chunk=3)
        for n in (1, 2)
    ]
    for one, two in zip(*fronts, strict=True):
        assert_array_equal(one.F, two.F, "objectives on 1 and 2 devices")
        assert_array_equal(one.X, two.X, "decisions on 1 and 2 devices")


@pytest.fixture(scope="module")
def sweep_run(tiny_config, tmp_path_factory):
    root = tmp_path_factory.mktemp("sweep")
    targets = write_targets(root / "targets.csv", TARGETS)
    out = root / "run"
    assert sweep(tiny_config, out, "--targets", str(targets), "--seeds", "2") == 0
    return out


@pytest.mark.expensive  # minutes of compilation on 2 cores (the planner, its 1 kHz re-checks)
@pytest.mark.timeout(1200)
def test_sweep_rows_equal_lone_plans(sweep_run, tiny_config, tmp_path):
    rows = read_rows(sweep_run / "sweep.csv")
    assert len(rows) == len(TARGETS) * 2, "targets × seeds, in input order"
    assert rows[2]["status"].startswith("unreachable"), "the second target is out of reach"
    for row in (rows[1], rows[4]):
        target = ",".join(row[c] for c in HEADER.split(","))
        out = tmp_path / f"plan-{row['seed']}-{row['x_mm']}"
        argv = ["plan", "--config", str(tiny_config), f"--target={target}", "--seed", row["seed"]]
        assert cli.main([*argv, "--out", str(out)]) in (0, 3)
        summary = json.loads((out / "summary.json").read_text())
        pick = summary["pick"]
        for name, value in pick["objectives"].items():
            assert_allclose(float(row[name]), value, rtol=PICK_RTOL, err_msg=name)
        assert row["feasible"] == str(pick["feasible"]).lower()
        at_lower = summary["decision_bounds"]["pick"]["interval"]["lower"]
        assert int(row["pick_intervals_at_lower"]) == len(at_lower), "the pick's Δt at the bound"
    with np.load(sweep_run / "fronts.npz") as fronts:
        assert fronts["F"].shape[0] == len(rows) and fronts["size"][2] == 0
    seconds = json.loads((sweep_run / "summary.json").read_text())["seconds"]
    stages = [seconds.pop(name) for name in ("search", "check", "polish", "pick", "files")]
    assert all(spent > 0 for spent in stages), f"every stage took time: {stages}"
    assert sum(stages) <= seconds["wall"], "the stages within the run"


@pytest.mark.expensive  # a fresh process compiles the planner anew
@pytest.mark.timeout(1200)
def test_sweep_rows_are_the_same_on_1_and_8_devices(sweep_run, tiny_config, tmp_path):
    targets = sweep_run.parent / "targets.csv"
    rows = {}
    for n_devices in (1, 8):  # on XLA:CPU's default emitters, as tests.subprocesses says why
        flags = f"{default_emitter_flags()} --xla_force_host_platform_device_count={n_devices}"
        env = os.environ | {"XLA_FLAGS": flags}
        out = tmp_path / f"devices-{n_devices}"
        command = [
            sys.executable,
            "-m",
            "hexjax",
            "sweep",
            "plan",
            "--config",
            str(tiny_config),
            "--targets",
            str(targets),
            "--seeds",
            "2",
            "--out",
            str(out),
        ]
        subprocess.run(command, cwd=ROOT, env=env, check=True, capture_output=True)
        manifest = json.loads((out / "manifest.json").read_text())
        assert manifest["status"] == "ok"
        rows[n_devices] = (out / "sweep.csv").read_text()
    assert rows[8] == rows[1]


@pytest.mark.expensive  # shares the sweep run above
@pytest.mark.timeout(1200)
def test_resumed_sweep_ends_with_the_same_rows(sweep_run, tmp_path):
    copy = interrupted_sweep(sweep_run, tmp_path / "run")
    assert cli.main(["sweep", "plan", "--resume", str(copy)]) == 0
    assert (copy / "sweep.csv").read_text() == (sweep_run / "sweep.csv").read_text()
