"""Sizes checked before work: a gain grid's cells, a sweep's problems and seeds, an
animation's frames, a closed loop's steps and memory. Each refused at once with exit status 2
and a message naming the size and how to split the work, before any run folder, any row or
any compilation.

Run on its own: `pytest -n 0 tests/test_size_guards.py`.
"""

import time

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hexjax import cli
from hexjax.jobs import simulate as simulate_job
from tests.animation_runs import write_plan_run
from tests.helpers import DEFAULT_CONFIG, default_config, printed


def _refused(capsys, argv: list[str]) -> str:
    """What a command that must exit 2 at once printed."""
    start = time.perf_counter()
    status = cli.main(argv)
    message = printed(capsys)
    assert status == 2, message
    assert time.perf_counter() - start < 30, "refused before any work"
    assert "Traceback" not in message, message
    return message


def test_a_gain_grid_of_ten_billion_cells_is_refused_at_once(tmp_path, capsys):
    out = tmp_path / "grid"
    axes = ["--param", "kp_rate=0.01:1:100000:log", "--param", "kd_rate=0.001:0.1:100000:log"]
    message = _refused(capsys, ["sweep", "gains", *axes, "--out", str(out)])
    assert "kp_rate 100,000 × kd_rate 100,000 values: cells: 10,000,000,000, more than" in message
    assert "split the sweep" in message, message
    assert not out.exists(), "no run folder"


@pytest.mark.parametrize(
    "option, field", [("--iterations", "n_iterations"), ("--particles", "n_particles")]
)
def test_a_swarm_too_large_or_too_long_is_refused_before_the_run(tmp_path, capsys, option, field):
    """3e9 iterations overflowed the swarm's int32 count and hung; 1e9 particles took the
    machine's memory."""
    out = tmp_path / "run"
    assert cli.main(["plan", option, "3000000000", "--out", str(out)]) == 2
    said = printed(capsys)
    assert f"planner.{field} = 3000000000: must be >=" in said and "<= 1e+06" in said, said
    assert not out.exists(), "refused before the run folder"


def test_an_axis_of_ten_billion_values_is_refused_before_it_is_made(tmp_path, capsys):
    message = _refused(capsys, ["sweep", "gains", "--param", "kp_rate=0.01:1:10000000000"])
    assert "--param 'kp_rate=0.01:1:10000000000': N: 10,000,000,000, more than" in message


def test_a_sweep_of_too_many_problems_is_refused(tmp_path, capsys):
    grid = ["--grid", "x_mm=-100:100:1001", "--grid", "y_mm=-100:100:1001"]
    message = _refused(capsys, ["sweep", "plan", *grid, "--out", str(tmp_path / "s")])
    assert "x_mm 1,001 × y_mm 1,001 × --seeds 1 values: cells: 1,002,001" in message
    message = _refused(capsys, ["sweep", "plan", "--grid", "x_mm=0:0:1", "--seeds", "2000000"])
    assert "--seeds: 2,000,000, more than" in message


def test_seeds_past_the_prngs_range_are_refused_before_any_row(tmp_path, capsys):
    out = tmp_path / "seeds"
    last = str(2**63 - 1)
    argv = ["sweep", "plan", "--grid", "x_mm=0:0:1", "--seed", last, "--seeds", "2"]
    message = _refused(capsys, [*argv, "--out", str(out)])
    assert f"--seed {last}: --seeds 2 use the seeds {last} … {2**63}, past {last}" in message
    assert f"give --seed {2**63 - 2} or less" in message
    assert not out.exists(), "no run folder, no row"


@pytest.mark.parametrize("verb", [["tune"], ["sweep", "plan", "--grid", "x_mm=0:0:1"]])
def test_a_seed_past_the_prngs_range_is_an_argument_error(verb, capsys):
    assert cli.main([*verb, "--seed", str(2**63)]) == 2
    assert f"expected a whole number from 0 to {2**63 - 1}" in printed(capsys)


def test_a_tune_seed_past_the_range_of_its_cases_is_refused(tmp_path, capsys):
    message = _refused(capsys, ["tune", "--seed", str(2**63 - 2), "--out", str(tmp_path / "t")])
    assert "the cases' and plants' sensor noises use the seeds" in message, message


@pytest.mark.parametrize(
    "args, says",
    [
        (["--speed", "0.00001"], "--speed 1e-05: expected a number from 0.001 to 1000"),
        (["--fps", "0.001"], "--fps 0.001: expected a number from 1 to 100"),
        (["--fps", "1000"], "--fps 1000: expected a number from 1 to 100"),
        (["--speed", "0.001"], "0.8 s motion at --speed 0.001 and 25 fps: frames: 20,001, more"),
    ],
)
def test_an_animation_of_too_many_frames_or_an_unplayable_rate_is_refused(
    args, says, tmp_path, capsys
):
    run = write_plan_run(tmp_path / "run")
    message = _refused(capsys, ["animate", str(run), *args])
    assert says in message, message
    assert not (run / "animation.gif").exists()


def _case(tmp_path, simulation: str) -> str:
    case = tmp_path / "case.yaml"
    case.write_text(f"base: {DEFAULT_CONFIG}\nsimulation: {{{simulation}}}\n")
    return str(case)


def test_a_closed_loop_too_large_for_the_memory_is_refused_before_allocation(tmp_path, capsys):
    out = tmp_path / "sim"
    argv = ["simulate", "--case", _case(tmp_path, "time_step_s: 1.0e-9"), "--out", str(out)]
    message = _refused(capsys, argv)
    assert "10,000,000,000 control steps: about 6.8e+03 GB of memory, more than 50%" in message
    assert "a longer time_step_s or a shorter duration_s" in message, message
    assert not out.exists()


def test_a_time_step_longer_than_the_duration_is_refused(tmp_path, capsys):
    argv = ["simulate", "--case", _case(tmp_path, "time_step_s: 20")]
    message = _refused(capsys, [*argv, "--out", str(tmp_path / "sim")])
    assert "duration_s = 10 and time_step_s = 20: 0 control step(s); a run needs 2" in message


def test_a_gain_chunk_too_large_for_the_memory_is_refused(tmp_path, capsys):
    param = ["--param", "kp_rate=0.01:1:1000000", "--chunk", "1000000"]
    message = _refused(capsys, ["sweep", "gains", *param, "--out", str(tmp_path / "g")])
    assert "control steps of each of 1,000,000 runs side by side: about" in message
    assert "fewer cells a chunk (--chunk)" in message, message
    assert not (tmp_path / "g").exists(), "refused before a run folder"


def test_sweep_gains_without_a_planned_path_advises_only_its_own_options(
    tmp_path, capsys, monkeypatch
):
    monkeypatch.chdir(tmp_path)  # no runs/plan/trajectory.csv here
    case = DEFAULT_CONFIG.parent / "cases" / "case4.yaml"
    argv = ["sweep", "gains", "--case", str(case), "--config", str(DEFAULT_CONFIG)]
    message = _refused(capsys, [*argv, "--param", "kp_rate=0.1:1:2", "--out", "g"])
    assert "reference runs/plan/trajectory.csv does not exist" in message, message
    assert "--reference" not in message and "simulation.reference" in message


def test_tune_seed_seeds_the_sensor_noise_of_its_cases(tmp_path, capsys, monkeypatch):
    from hexjax.jobs import tune as tune_job

    monkeypatch.setattr(simulate_job, "build_reference", lambda case: jnp.zeros(3))
    batch, _ = tune_job.training_batch(default_config(), seed=7)
    keys = [jax.random.PRNGKey(7 + i) for i in range(batch.key.shape[0])]
    np.testing.assert_array_equal(batch.key, np.stack(keys), err_msg="case i: seed 7 + i")
    seen = {}
    monkeypatch.setattr(tune_job, "run", lambda *a, **kw: seen.update(kw) or _Stop.throw())
    with pytest.raises(_Stop):
        cli.main(["tune", "--seed", "7", "--out", str(tmp_path / "t")])
    assert seen["seed"] == 7, "the command line passes --seed to the run"


class _Stop(Exception):
    @classmethod
    def throw(cls):
        raise cls


def test_workspace_says_on_the_console_how_its_samples_were_rounded(tmp_path, capsys, monkeypatch):
    from hexjax.jobs import workspace as workspace_job

    monkeypatch.setattr(workspace_job, "run", lambda *a, **kw: _Stop.throw())
    with pytest.raises(_Stop):
        cli.main(["workspace", "--samples", "1000", "--out", str(tmp_path / "w")])
    said = printed(capsys)
    assert "--samples 1000: 100000 poses a box, rounded up to whole chunks of 100000" in said
    message = _refused(capsys, ["workspace", "--samples", str(10**12)])
    assert "--samples: 1,000,000,000,000, more than the 1,000,000,000 allowed" in message
