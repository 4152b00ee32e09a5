"""`hexjax plan` on a tiny budget: its files, their consistency, and checkpoint resume (in
this process, and of a subprocess stopped by SIGINT)."""

import json
import shlex
import signal

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import yaml
from numpy.testing import assert_allclose, assert_array_equal

from hexjax import cli
from hexjax.config import convert, load_config, with_overlay
from hexjax.errors import InputError
from hexjax.files.runs import run_directory
from hexjax.jobs import plan
from hexjax.jobs.plan_outputs import AXES, DECISION_NAMES, TRAJECTORY_COLUMNS
from hexjax.jobs.plan_problem import planning_problem
from hexjax.moo import mopso
from hexjax.planning import front_polish, search, stack
from hexjax.planning.pick import Pick, choose, choose_polished, pick_index, recheck
from hexjax.planning.settings import check_capacity, polish_batch
from hexjax.planning.trajectory import OBJECTIVE_NAMES
from tests.helpers import planner_config, printed
from tests.subprocesses import finish, manifest, signal_once_started, start

TINY_PLANNER = dict(
    n_particles=8, n_repository=8, n_iterations=4, n_samples=32, checkpoint_every=2, polish=False
)  # the polish's gradient program takes minutes to compile: see the expensive test
FILES = (
    "config.yaml",
    "manifest.json",
    "summary.json",
    "pareto.csv",
    "trajectory.csv",
    "checkpoint.npz",
    "pareto_front.png",
    "task_space.png",
    "joint_space.png",
    "report.html",
)
# Long enough that a signal sent once the first checkpoint is written lands before the end;
# the programs of `TINY_PLANNER` (the iteration count is an argument of theirs, not a shape).
LONGER_PLANNER = TINY_PLANNER | dict(n_iterations=40)
CSV_RTOL = 1e-8  # trajectory.csv holds 10 significant digits
ARC_RTOL = 1e-5  # trapezoid of exact speeds against the polyline through 1 ms samples
FLOAT32_RTOL = 1e-5  # a float32 search's objectives against their float64 evaluation
KEYS = jax.random.key(0)[None]  # one problem's key, seed 0


@pytest.fixture(scope="module")
def tiny_config(tmp_path_factory):
    return planner_config(tmp_path_factory.mktemp("config") / "tiny.yaml", **TINY_PLANNER)


@pytest.fixture(scope="module")
def whole_run(tiny_config, tmp_path_factory):
    out = tmp_path_factory.mktemp("plan")
    assert cli.main(["plan", "--config", str(tiny_config), "--out", str(out)]) == 0
    return out


def read_csv(path):
    header = path.read_text().splitlines()[0].split(",")
    return header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def test_writes_every_file(whole_run):
    missing = [name for name in FILES if not (whole_run / name).is_file()]
    assert not missing, f"missing outputs: {missing}"
    summary = json.loads((whole_run / "summary.json").read_text())
    assert set(summary["pick"]["objectives"]) == set(OBJECTIVE_NAMES)
    for key in ("feasible", "min_margins"):
        assert key in summary["pick"], key
    for key in ("pareto_size", "evaluations", "wall_s"):
        assert key in summary, key
    assert json.loads((whole_run / "manifest.json").read_text())["status"] == "ok"

    header, rows = read_csv(whole_run / "pareto.csv")
    assert tuple(header) == OBJECTIVE_NAMES + DECISION_NAMES, "pareto.csv columns"
    assert rows.shape == (summary["pareto_size"], 3 + 36)


def test_recorded_objectives_match_trajectory_csv(whole_run):
    summary = json.loads((whole_run / "summary.json").read_text())
    objectives = summary["pick"]["objectives"]
    header, rows = read_csv(whole_run / "trajectory.csv")
    assert tuple(header) == TRAJECTORY_COLUMNS, "trajectory.csv columns"
    column = {name: rows[:, i] for i, name in enumerate(header)}
    t = column["t"]
    assert np.max(np.diff(t)) <= 1e-3 + 1e-12, "sampled at 1 kHz or finer"
    assert_allclose(objectives["time_s"], t[-1], rtol=CSV_RTOL, err_msg="time_s")

    tau = np.stack([column[f"tau{i}"] for i in range(1, 7)], axis=1)
    assert_allclose(
        objectives["mean_abs_torque_Nm"], np.mean(np.abs(tau)), rtol=CSV_RTOL, err_msg="torque"
    )

    length = load_config(whole_run / "config.yaml").characteristic_length
    pose = np.stack([column[a] for a in AXES], axis=1)
    steps = np.diff(pose, axis=0)
    polyline = np.sum(
        np.sqrt(np.sum(steps[:, :3] ** 2, axis=1) + length**2 * np.sum(steps[:, 3:] ** 2, axis=1))
    )
    assert_allclose(objectives["path_length"], polyline, rtol=ARC_RTOL, err_msg="path_length")

    margins = summary["pick"]["min_margins"]
    assert summary["pick"]["feasible"] == all(m > 0 for m in margins.values())


def test_resumed_run_ends_with_the_front_of_an_uninterrupted_run(whole_run, tmp_path):
    config, out = load_config(whole_run / "config.yaml"), tmp_path / "run"

    def interrupt(done, total):
        raise KeyboardInterrupt

    argv = ["hexjax", "plan", "--out", str(out)]
    with pytest.raises(KeyboardInterrupt), run_directory("plan", out, config, seed=0, argv=argv):
        plan.run(config, out, seed=0, progress=interrupt)
    assert (out / plan.CHECKPOINT).is_file(), "checkpoint written before the interruption"
    assert not (out / "pareto.csv").exists(), "interrupted before the end"

    assert cli.main(["plan", "--resume", str(out)]) == 0
    for name in ("pareto.csv", "trajectory.csv"):
        assert_array_equal(read_csv(out / name)[1], read_csv(whole_run / name)[1], name)


def test_a_checkpoint_of_another_run_is_refused_on_resume_naming_what_differs(
    whole_run, tmp_path, monkeypatch, capsys
):
    """The issue's case, mirrored: a checkpoint of one swarm size (here `whole_run`'s 8
    particles) put into the folder of an interrupted run of another (40) was resumed, the
    summary saying 40 over the other run's front."""
    config = with_overlay(load_config(whole_run / "config.yaml"), {"planner": {"n_particles": 40}})
    out = tmp_path / "run"
    argv = ["hexjax", "plan", "--particles", "40", "--out", str(out)]
    with pytest.raises(KeyboardInterrupt), run_directory("plan", out, config, seed=0, argv=argv):
        raise KeyboardInterrupt  # before its first checkpoint
    (out / plan.CHECKPOINT).write_bytes((whole_run / plan.CHECKPOINT).read_bytes())
    monkeypatch.setattr(plan, "plan", lambda *a, **k: pytest.fail("the search ran"))
    capsys.readouterr()
    assert cli.main(["plan", "--resume", str(out)]) == 2
    said = printed(capsys)
    assert "checkpoint.npz was saved by another run" in said, said
    assert "config.planner.n_particles: 8 there, 40 here" in said, said
    with pytest.raises(InputError, match="config.planner.n_particles: 8 there, 40 here"):
        plan.run(config, out, seed=0, resume=True)
    with pytest.raises(InputError, match="seed: 0 there, 1 here"):
        plan.run(load_config(whole_run / "config.yaml"), whole_run, seed=1, resume=True)


@pytest.mark.timeout(400)
def test_sigint_stops_a_plan_and_its_resume_command_ends_on_the_same_front(tmp_path):
    """Only the interrupted run is a subprocess (a real SIGINT); the runs before and after it
    are in-process, on the programs compiled for `whole_run` above, which the subprocess loads
    from the compilation and program caches."""
    config = planner_config(tmp_path / "longer.yaml", **LONGER_PLANNER)
    seed, whole, out = "5", tmp_path / "whole", tmp_path / "stopped"
    argv = ["plan", "--config", str(config), "--seed", seed, "--out"]
    assert cli.main([*argv, str(whole)]) in (0, 3), "the uninterrupted run"

    process = start([*argv, str(out)])
    # Once a checkpoint is written: the resume continues from it, not from the start.
    signal_once_started(process, out, signal.SIGINT, ready="checkpoint.npz")
    status, output = finish(process)
    assert status == 130, f"exit {status}:\n{output}"
    stopped = manifest(out)
    assert (stopped["status"], stopped["signal"]) == ("interrupted", "SIGINT"), stopped
    assert "Traceback" not in output, output
    hint = [line for line in output.splitlines() if line.startswith("resume with: ")]
    assert hint, f"no resume command printed:\n{output}"
    command = shlex.split(hint[-1].removeprefix("resume with: "))
    assert command[-2:] == ["--resume", str(out)], command
    assert "--out" not in command and "plan" in command, command
    assert (out / "checkpoint.npz").is_file(), "the checkpoint to resume from"
    resumed = command[command.index("plan") :]  # after `hexjax` or `python -m hexjax`
    assert cli.main(resumed) in (0, 3), "the resumed run"
    finished = manifest(out)
    assert finished["status"] == "ok" and finished["seed"] == int(seed), finished
    assert finished["resumes"]["status"] == "interrupted", finished
    assert_array_equal(read_csv(out / "pareto.csv")[1], read_csv(whole / "pareto.csv")[1])


def test_unreachable_target_is_rejected_naming_the_legs(tiny_config, tmp_path, capsys):
    status = cli.main(
        [
            "plan",
            "--config",
            str(tiny_config),
            "--out",
            str(tmp_path / "run"),
            "--target",
            "0,0,5000,0,0,0",
        ]
    )
    assert status == 2
    message = printed(capsys)
    assert "leg 1" in message
    assert "pose [x, y, z mm, roll, pitch, yaw deg] = [0.0, 0.0, 5000.0" in message, "verbatim"
    assert not (tmp_path / "run").exists(), "no run directory for a rejected target"


def test_a_target_past_the_workspace_exits_3_saying_no_member_is_feasible(
    tiny_config, tmp_path, capsys
):
    out = tmp_path / "run"
    argv = ["plan", "--config", str(tiny_config), "--out", str(out), "--target", "0,0,190,0,0,0"]
    assert cli.main(argv) == 3, "reachable, but past the workspace box: no feasible pick"
    message = printed(capsys)
    assert "no member of the front is feasible at the re-check step" in message
    assert "the next best was taken" not in message
    assert json.loads((out / "summary.json").read_text())["pick"]["feasible"] is False


def test_pick_is_the_least_equal_weight_sum_of_normalised_objectives():
    objectives = np.array([[1.0, 10.0, 100.0], [2.0, 20.0, 50.0], [3.0, 12.0, 60.0]])
    # Normalised: [0, 0, 1], [0.5, 1, 0], [1, 0.2, 0.2] → sums 1, 1.5, 1.4.
    assert pick_index(objectives, (1, 1, 1)) == 0
    assert pick_index(objectives, (0, 0, 1)) == 1
    assert pick_index(np.ones((3, 3)), (1, 1, 1)) == 0, "a degenerate front"


def test_search_at_low_fidelity_is_reported_against_the_full_one(whole_run):
    summary = json.loads((whole_run / "summary.json").read_text())
    fidelity = summary["fidelity"]
    assert fidelity["search"] == "low", "the default config searches at low fidelity"
    # 4 nodes a span against 32 uniform samples, whose own error is ~1e-3.
    for name, error in fidelity["largest_relative_error"].items():
        assert error < 1e-2, f"{name}: low fidelity off by {error:.1e}"
    assert fidelity["largest_relative_error"]["time_s"] < 1e-14, "t_6 is exact"
    infeasible = len(fidelity["infeasible_at_full"])
    assert summary["pareto_feasible"] + infeasible <= summary["pareto_size"], "counts"


def test_an_objective_constant_up_to_round_off_does_not_sway_the_pick():
    # A motion from home to home: no path, the holding torque the same but for round-off.
    objectives = np.array([[1.0, 0.0, 1.7 + 2e-16], [0.5, 0.0, 1.7 + 6e-16], [0.8, 0.0, 1.7]])
    assert pick_index(objectives, (1, 1, 1)) == 1, "the fastest, not the torque's noise"


def test_a_pick_that_fails_its_recheck_gives_way_to_the_next_best(tiny_config):
    config = load_config(tiny_config)
    planning = planning_problem(config)
    lower, upper = (np.asarray(b) for b in (planning.problem.lower, planning.problem.upper))
    decisions = np.random.default_rng(0).uniform(lower, upper, (3, lower.size))
    decisions[0, -6:] = 0.01  # a 60 ms motion: far beyond the servo limits
    objectives = np.array([[0.06, 0.1, 1.0], [2.0, 0.2, 2.0], [3.0, 0.3, 3.0]])
    front = mopso.Result(decisions, objectives, np.zeros(3), {}, 3, None)
    # Beside it in the batch, the same front less its first member: its best passes at once.
    rest = mopso.Result(decisions[1:], objectives[1:], np.zeros(2), {}, 2, None)
    capacity = check_capacity(convert.planner_settings(config.planner))
    lanes = stack([planning, planning])
    (pick, rejected), (other, none) = choose(
        lanes, [front, rest], (1, 1, 1), config.planner.check_step, capacity
    )
    assert rejected == [0], "the infeasible best member is rejected at the re-check"
    assert pick.index == 1 and pick.feasible, "the next best feasible member is taken"
    assert_array_equal(pick.decision, decisions[1])
    assert none == [] and other.index == 0, "the other problem's best passed in the first round"
    assert_array_equal(other.objectives, pick.objectives), "the same member, re-checked alike"


def test_a_lone_plan_is_a_batch_of_batch_problems_lanes_one_by_default_on_a_cpu(
    tiny_config, monkeypatch
):
    """The search's batch: the configured `planner.batch_problems`, one live; by default on
    a CPU only the live one (each placeholder lane costs as much bookkeeping as a problem)."""
    lanes = []

    class Stop(Exception):
        pass

    def spy(problems, keys, *args, live, **kwargs):
        lanes.append((problems.lower.shape[0], int(np.sum(live))))
        raise Stop

    monkeypatch.setattr(mopso, "run_batch", spy)
    config = load_config(tiny_config)
    for batch in (None, 3):
        spec = with_overlay(config, {"planner": {"batch_problems": batch}}).planner
        with pytest.raises(Stop):
            search.search(stack([planning_problem(config)]), KEYS, convert.planner_settings(spec))
    assert lanes == [(1, 1), (3, 1)]


def test_on_a_cpu_the_search_takes_4_full_fidelity_1_the_polish_8_unless_set(tiny_config):
    config = load_config(tiny_config)
    planning = planning_problem(config)
    assert (planning.problem.batch_size, planning.exact.batch_size) == (4, 1)
    assert polish_batch(convert.planner_settings(config.planner)) == 8
    chosen = with_overlay(config, {"planner": {"evaluation_batch": 2, "polish_batch": 7}})
    planning = planning_problem(chosen)
    assert (planning.problem.batch_size, planning.exact.batch_size) == (2, 2)
    assert polish_batch(convert.planner_settings(chosen.planner)) == 7


@pytest.mark.expensive  # minutes to compile the polish's gradient; cheap: the two tests below
def test_polished_pick_dominates_or_equals_the_no_polish_pick(tiny_config, tmp_path):
    data = yaml.safe_load(tiny_config.read_text())
    data["planner"].update(polish=True, polish_hypervolume_steps=4)
    config = tmp_path / "polish.yaml"
    config.write_text(yaml.safe_dump(data))
    runs = {"polish": tmp_path / "polish", "no-polish": tmp_path / "no-polish"}
    assert cli.main(["plan", "--config", str(config), "--out", str(runs["polish"])]) == 0
    argv = ["plan", "--config", str(config), "--out", str(runs["no-polish"]), "--no-polish"]
    assert cli.main(argv) == 0
    summary = json.loads((runs["polish"] / "summary.json").read_text())
    without = json.loads((runs["no-polish"] / "summary.json").read_text())
    polished = summary["polish"]
    assert 0 <= polished["accepted"] <= polished["members"]
    assert 0 <= polished["gap_members"] <= polished["gap_rays"]
    climbed = polished["hypervolume"]
    assert 0 < climbed["before"] <= climbed["after"], "the climb never loses hypervolume"
    assert climbed["members"] <= polished["members"]
    assert summary["pareto_size"] <= data["planner"]["n_repository"] + 1, "capacity kept"
    pick, unpolished = summary["pick"]["objectives"], polished["unpolished_pick"]
    assert summary["pick"]["feasible"], "the pick holds at 1 kHz"
    assert all(pick[k] <= unpolished[k] for k in pick), f"{pick} against {unpolished}"
    # The same member, re-checked by the two runs' programs: equal up to summation order.
    assert without["pick"]["objectives"] == pytest.approx(unpolished, rel=1e-12, abs=0), (
        "the unpolished pick is --no-polish's"
    )


def test_a_climb_is_kept_only_where_feasible_and_only_if_it_raises_the_hypervolume():
    X = np.arange(8.0).reshape(4, 2)
    F = np.array([[0.0, 1.0], [0.4, 0.6], [0.6, 0.4], [1.0, 0.0]])
    CV = np.zeros(4)
    lowest, spread = np.zeros(2), np.ones(2)
    y = X + 100.0
    better = F - np.array([[0.0, 0.0], [0.1, 0.1], [0.3, 0.0], [0.0, 0.0]])
    cv = np.array([0.0, 0.0, 0.5, 0.0])  # the third's result violates: it stays
    # A member moved onto another's point, dominated: out, and the volume shrinks: all kept.
    worse = F.copy()
    worse[1] = [0.6, 0.45]
    # The two as two problems of one batch: each kept or not on its own.
    kept = front_polish._kept_if_higher(
        {0: (X, F, CV), 1: (X, F, CV)},
        {0: (y, better, cv), 1: (y, worse, np.zeros(4))},
        {0: (lowest, spread), 1: (lowest, spread)},
        2,
        4,
    )
    X_k, F_k, CV_k, before, after = kept[0]
    assert after > before
    assert_array_equal(F_k, [better[0], better[1], F[2], better[3]])
    assert_array_equal(X_k, [y[0], y[1], X[2], y[3]])
    X_k, F_k, _, before, after = kept[1]
    assert after == before and X_k is X and F_k is F


def _front(decisions, objectives):
    return mopso.Result(decisions, objectives, np.zeros(len(decisions)), {}, 0, None)


def test_the_polished_pick_is_never_worse_than_the_unpolished_one_at_the_recheck(tiny_config):
    config = load_config(tiny_config)
    spec, planning = convert.planner_settings(config.planner), planning_problem(config)
    capacity = check_capacity(spec)
    lower, upper = (np.asarray(b) for b in (planning.problem.lower, planning.problem.upper))
    fast, slow = np.random.default_rng(1).uniform(lower, upper, (2, lower.size))
    fast[-6:], slow[-6:] = 0.1, 0.9  # 0.6 s and 5.4 s motions
    lanes = stack([planning, planning])
    unpolished = Pick(0, fast, *recheck(lanes, {1: fast}, spec.check_step, capacity)[1])
    assert unpolished.feasible
    f_fast = unpolished.objectives
    claimed = f_fast - 1.0  # the slow member claims to dominate: its re-check says otherwise
    fronts = [
        _front(np.stack([slow, fast]), np.stack([claimed, f_fast])),
        _front(slow[None], claimed[None]),
    ]
    args = ([unpolished] * 2, [f_fast] * 2, spec.weights, spec.check_step, capacity)
    (pick, rejected, _), (kept_pick, kept_rejected, kept) = choose_polished(lanes, fronts, *args)
    assert rejected == [0], "the slow member fails the comparison at the re-check"
    assert pick.index == 1 and np.all(pick.objectives <= unpolished.objectives)

    assert kept_rejected == [0] and kept_pick.index == 1, "the unpolished pick stays, appended"
    assert_array_equal(kept.X[kept_pick.index], fast)
    assert_array_equal(kept_pick.objectives, unpolished.objectives)


def test_a_float32_search_computes_in_float32_and_returns_its_front_in_float64(tiny_config):
    config = with_overlay(load_config(tiny_config), {"planner": {"search_dtype": "float32"}})
    planning = planning_problem(config)
    float_types = []

    def on_chunk(done, states):
        leaves = jax.tree.leaves(states)
        float_types.extend({str(a.dtype) for a in leaves if jnp.issubdtype(a.dtype, jnp.floating)})

    settings = convert.planner_settings(config.planner)
    (front,) = search.search(stack([planning]), KEYS, settings, callback=on_chunk)
    assert set(float_types) == {"float32"}, "every float the search carries"
    assert (front.X.dtype, front.F.dtype, front.CV.dtype) == (np.float64,) * 3
    assert_array_equal(front.X, front.X.astype(np.float32), "decisions found in float32")
    rows = np.ones(len(front.X), bool)
    in_float64 = jax.jit(mopso.evaluate)(planning.problem, jnp.asarray(front.X), rows)
    f64 = np.asarray(in_float64.f)
    assert_allclose(front.F, f64, rtol=FLOAT32_RTOL, err_msg="float32 objectives")
    assert not np.array_equal(front.F, f64), "evaluated in float32, not float64"


def test_plan_dtype_float32_is_recorded_and_its_run_resumes_on_the_same_front(
    tiny_config, tmp_path
):
    whole, resumed = tmp_path / "whole", tmp_path / "resumed"
    argv = ["plan", "--config", str(tiny_config), "--dtype", "float32"]
    assert cli.main([*argv, "--out", str(whole)]) == 0
    assert load_config(whole / "config.yaml").planner.search_dtype == "float32"
    assert json.loads((whole / "summary.json").read_text())["fidelity"]["search_dtype"] == "float32"
    with np.load(whole / plan.CHECKPOINT) as arrays:
        kinds = {arrays[name].dtype for name in arrays.files if arrays[name].dtype.kind == "f"}
    assert kinds == {np.dtype(np.float32)}, "the checkpoint holds the float32 search"

    def interrupt(done, total):
        raise KeyboardInterrupt

    config = load_config(whole / "config.yaml")
    started = run_directory("plan", resumed, config, seed=0, argv=argv)
    with pytest.raises(KeyboardInterrupt), started:
        plan.run(config, resumed, seed=0, progress=interrupt)
    assert cli.main(["plan", "--resume", str(resumed)]) == 0
    for name in ("pareto.csv", "trajectory.csv"):
        assert_array_equal(read_csv(resumed / name)[1], read_csv(whole / name)[1], name)
