"""What a fresh battery of unusual inputs found still wrong, each now checked before the run
folder and said as it is: a case's own `base:`, a damaged manifest or `sweep.json`, a
`--vary` value or a CSV refused only inside the run, per-case sizes of a tuning, a resumed
sweep's memory, Ctrl-C while the command line starts, a progress bar without its total, the
gap rays of a polished front, CSV inputs of any size. The jobs are stand-ins where a test
must not compute.

Run on its own: `pytest -n 0 tests/test_cli_checks_first.py`.
"""

import json
import os
import subprocess
import sys
import textwrap
import warnings

import numpy as np
import pytest
import yaml

from hexjax import cli
from hexjax.cli import common
from hexjax.files import csv_reader, pose_csv, saved
from hexjax.files.runs import read_manifest, run_directory
from hexjax.jobs import plan, simulate, sweep_gains, sweep_plan
from hexjax.jobs import tune as tune_job
from hexjax.moo import polish
from tests.helpers import DEFAULT_CONFIG, ROOT, printed

THESIS = yaml.safe_load(DEFAULT_CONFIG.read_text())


class _Reached(Exception):
    """Raised in place of a job: the command got to it."""

    @classmethod
    def throw(cls, *args, **kwargs):
        raise cls


@pytest.fixture
def captured(monkeypatch):
    """`simulate.run_config` records the config it gets, then raises `_Reached`; XLA_FLAGS
    restored after the test."""
    monkeypatch.setenv("XLA_FLAGS", os.environ.get("XLA_FLAGS", ""))
    seen = []

    def run_config(config, seed=0):
        seen.append(config)
        raise _Reached

    monkeypatch.setattr(simulate, "run_config", run_config)
    return seen


def _config(path, **simulation):
    """The default config with these `simulation` values, written to `path`."""
    data = THESIS | {"simulation": THESIS["simulation"] | simulation}
    path.write_text(yaml.safe_dump(data))
    return path


def test_a_cases_own_base_is_used_unless_config_is_given(tmp_path, captured, capsys):
    """`--config`'s default replaced every case's `base:` without a word."""
    base = _config(tmp_path / "base.yaml", duration_s=0.25)
    case = tmp_path / "case.yaml"
    case.write_text("base: base.yaml\ntitle: short\n")
    with pytest.raises(_Reached):
        cli.main(["simulate", "--case", str(case), "--out", str(tmp_path / "a")])
    assert captured[-1].simulation.duration == 0.25, "the case's own base"
    assert "in place of" not in printed(capsys)
    with pytest.raises(_Reached):
        argv = ["simulate", "--case", str(case), "--config", str(DEFAULT_CONFIG)]
        cli.main([*argv, "--out", str(tmp_path / "b")])
    assert captured[-1].simulation.duration == 10.0, "--config given: it replaces the base"
    said = printed(capsys)
    assert f"--config {DEFAULT_CONFIG} in place of {base}, the base: of case {case}" in said


def _damaged_manifest_beside_a_checkpoint(out):
    out.mkdir()
    saved.save(out / saved.CHECKPOINT, {"x": np.zeros(3)}, saved.fingerprint("plan"))
    (out / "manifest.json").write_text('{"command": ["hexjax", "plan"], "verb": "pl')


@pytest.mark.parametrize("option", ["--out", "--resume"])
def test_a_damaged_manifest_is_named_with_one_remedy(option, tmp_path, monkeypatch, capsys):
    """It gave `--resume` as the remedy for `--out`, and for `--resume` 'no plan run there'."""
    monkeypatch.setattr(plan, "run", lambda *a, **kw: pytest.fail("the job ran"))
    out = tmp_path / "run"
    _damaged_manifest_beside_a_checkpoint(out)
    argv = ["plan", option, str(out), "--particles", "4", "--iterations", "1"]
    assert cli.main(argv if option == "--out" else argv[:3]) == 2
    said = printed(capsys)
    assert f"{out / 'manifest.json'} is damaged" in said, said
    assert "pass --force to discard it and start over" in said and "--resume" not in said
    assert (out / saved.CHECKPOINT).exists(), "nothing discarded without --force"


def test_a_vary_value_the_config_refuses_leaves_no_run_folder(tmp_path, capsys):
    """Only the ends of an axis were checked: branch 0, the middle of -1:1:3, failed inside
    the run, leaving a folder that a later run refused."""
    out = tmp_path / "sweep"
    argv = ["sweep", "plan", "--vary", "geometry.branch=-1:1:3", "--out", str(out)]
    assert cli.main([*argv, "--particles", "4", "--iterations", "1"]) == 2
    said = printed(capsys)
    assert "--vary geometry.branch=-1:1:3: the value 0: " in said and "+1 or -1" in said, said
    assert not out.exists()


def test_a_semicolon_separated_reference_is_refused_before_the_run_folder(
    tmp_path, captured, capsys
):
    csv = tmp_path / "semi.csv"
    csv.write_text("t;x;y;z;roll;pitch;yaw\n0;0;0;0;0;0;0\n1;0;0;0;0;0;0\n")
    out = tmp_path / "sim"
    assert cli.main(["simulate", "--reference", str(csv), "--out", str(out)]) == 2
    said = printed(capsys)
    assert "is one cell of names separated by ';'; a CSV file separates its cells by" in said
    assert not out.exists() and captured == []


def test_a_missing_case_reference_leaves_no_gains_run_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sweep_gains, "run", lambda *a, **kw: pytest.fail("the job ran"))
    case = tmp_path / "case.yaml"
    case.write_text(f"base: {DEFAULT_CONFIG}\nsimulation: {{reference: {tmp_path}/gone.csv}}\n")
    out = tmp_path / "gains"
    argv = ["sweep", "gains", "--case", str(case), "--param", "kp_rate=0.1:1:2"]
    assert cli.main([*argv, "--out", str(out)]) == 2
    assert f"reference {tmp_path}/gone.csv does not exist" in printed(capsys)
    assert not out.exists()


def _interrupted_gains(out, config, definition: dict) -> None:
    """An interrupted `sweep gains` run folder recorded with this config and definition."""
    argv = ["hexjax", "sweep", "gains", "--param", "kp_rate=0.05:0.2:2", "--out", str(out)]
    with pytest.raises(KeyboardInterrupt), run_directory("sweep-gains", out, config, argv=argv):
        (out / "sweep.json").write_text(json.dumps(definition))
        raise KeyboardInterrupt


DEFINITION = {"params": ["kp_rate=0.05:0.2:2"], "tuned": None, "seed": 0, "chunk": 2}


def test_a_resumed_sweep_too_large_for_the_memory_is_refused_before_its_folder(
    tmp_path, monkeypatch, capsys
):
    from hexjax.config import load_config

    monkeypatch.setattr(sweep_gains, "run", lambda *a, **kw: pytest.fail("the job ran"))
    out = tmp_path / "gains"
    _interrupted_gains(out, load_config(_config(tmp_path / "c.yaml", time_step_s=1e-9)), DEFINITION)
    capsys.readouterr()
    assert cli.main(["sweep", "gains", "--resume", str(out)]) == 2
    said = printed(capsys)
    assert "control steps of each of 2 runs side by side: about" in said, said
    assert read_manifest(out)["status"] == "interrupted", "the run folder untouched"


@pytest.mark.parametrize("drop", ["seed", "chunk", "params"])
def test_a_sweep_definition_missing_a_field_is_named_on_resume(drop, tmp_path, capsys):
    """`sweep.json` without a key gave a KeyError traceback."""
    from hexjax.config import load_config

    out = tmp_path / "gains"
    damaged = {k: v for k, v in DEFINITION.items() if k != drop}
    _interrupted_gains(out, load_config(DEFAULT_CONFIG), damaged)
    capsys.readouterr()
    assert cli.main(["sweep", "gains", "--resume", str(out)]) == 2
    said = printed(capsys)
    assert f"{out / 'sweep.json'} is damaged ({drop} missing or malformed)" in said, said
    assert "pass --force (without --resume) to start it over" in said


def test_a_plan_sweep_definition_whose_fields_disagree_is_named(tmp_path):
    from hexjax.jobs import sweep

    spec = {"kind": "grid", "names": ["x_mm"], "inputs": [[0.0, 1.0]], "seeds": [0], "seed": 0}
    (tmp_path / "sweep.json").write_text(json.dumps(spec | {"axes": ["x_mm=0:1:2"]}))
    with pytest.raises(sweep_plan.InputError, match="do not agree"):
        sweep.read_definition(tmp_path, sweep_plan.DEFINITION_FIELDS, sweep_plan.definition_agrees)


@pytest.mark.parametrize(
    "duration, says",
    [
        (0.0001, "a run needs 2 or more"),  # checked inside the run, after its folder
        # a ValueError traceback from the closed loop's scan, after the folder and a compile
        (0.15, "tune.checkpoint_chunk = 100 does not divide the 150 training steps"),
    ],
)
def test_a_tuning_of_steps_it_cannot_run_is_refused_before_the_run_folder(
    duration, says, tmp_path, capsys
):
    config = tmp_path / "c.yaml"
    config.write_text(yaml.safe_dump(THESIS | {"tune": {"duration_s": duration}}))
    out = tmp_path / "tune"
    assert cli.main(["tune", "--config", str(config), "--out", str(out)]) == 2
    said = printed(capsys)
    assert "tune." in said and says in said, said
    assert not out.exists()


def test_tuning_cases_side_by_side_too_large_for_the_memory_are_refused(tmp_path):
    from hexjax.config import load_config

    config = load_config(_config(tmp_path / "c.yaml", time_step_s=1e-9))
    with pytest.raises(tune_job.ConfigError, match="runs side by side: about"):
        tune_job.check_sizes(config)


def test_ctrl_c_while_the_command_line_imports_exits_130_without_a_traceback():
    """A Ctrl-C in the seconds the imports take printed a KeyboardInterrupt traceback (or
    left numpy half imported, then a RecursionError)."""
    program = textwrap.dedent(
        """
        import os, signal, sys, time

        # as in a terminal, whatever this test runs under (a background job ignores SIGINT)
        signal.signal(signal.SIGINT, signal.default_int_handler)

        class Interrupt:  # Ctrl-C as the import of jax starts
            def find_spec(self, name, path=None, target=None):
                if name == "jax":
                    os.kill(os.getpid(), signal.SIGINT)
                    time.sleep(5)
                return None

        sys.meta_path.insert(0, Interrupt())
        sys.argv = ["hexjax", "export-mjcf"]
        from hexjax.__main__ import main
        sys.exit(main())
        """
    )
    env = os.environ | {"PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        [sys.executable, "-c", program], capture_output=True, text=True, env=env, timeout=60
    )
    output = done.stdout + done.stderr
    assert done.returncode == 130, output
    assert output.strip() == "interrupted", output


def test_the_progress_bar_shows_a_task_only_with_its_total():
    """A sweep's bar showed `chunks 0/None` until its first chunk."""
    bar = common.progress_bar()
    progress = common.track(bar, "chunks")
    assert bar.tasks == [], "no task before its total is known"
    progress(0, 7)
    assert [(t.completed, t.total) for t in bar.tasks] == [(0, 7)]
    progress(3, 7)
    assert [(t.completed, t.total) for t in bar.tasks] == [(3, 7)]


def test_a_sweeps_bar_gets_its_total_from_the_job(tmp_path, monkeypatch):
    bars = []

    def progress_bar():
        bars.append(common.progress_bar())
        return bars[-1]

    def job(config, out, definition, progress, notice):
        assert bars[-1].tasks == [], "nothing shown before the job knows its chunks"
        raise _Reached

    monkeypatch.setenv("XLA_FLAGS", os.environ.get("XLA_FLAGS", ""))
    monkeypatch.setattr("hexjax.cli.sweep.progress_bar", progress_bar)
    monkeypatch.setattr(sweep_gains, "run", job)
    with pytest.raises(_Reached):
        cli.main(["sweep", "gains", "--param", "kp_rate=0.1:1:2", "--out", str(tmp_path / "g")])


# The normalised objectives of a tiny plan's front after its polish (seed 2): members moved
# below the lowest values the polish started from, so the lattice's faces were in range.
_POLISHED = [
    [-0.212, -0.399, -0.385],
    [-0.172, -0.829, -0.833],
    [-0.244, -0.356, -0.450],
    [0.141, -0.394, -1.599],
    [-0.173, -0.827, -0.865],
    [-0.216, -0.429, -0.339],
    [-0.118, -0.817, -1.183],
]


@pytest.mark.parametrize("f_hat", [_POLISHED, [[0.0, 1.0, 0.0], [1.0, 0.0, 0.2]]])
def test_gap_rays_have_finite_weights(f_hat):
    """A ray on the simplex's face (a zero coordinate) gave `1 / 0` in `ray_weights`: a raw
    RuntimeWarning on the console and a polish aimed at NaN weights."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _, directions = polish.gap_rays(np.array(f_hat), 100)
        weights = np.asarray(polish.ray_weights(directions))
    assert directions.size and np.all(directions > 0), directions
    assert np.all(np.isfinite(weights)) and np.allclose(weights.sum(axis=1), 1.0)


def _pose_rows(path, rows: int) -> None:
    lines = ["t,x,y,z,roll,pitch,yaw", *(f"{0.01 * i},0,0,0,0,0,0" for i in range(rows))]
    path.write_text("\n".join(lines) + "\n")


def test_a_csv_of_more_rows_than_the_limit_is_refused_naming_both(tmp_path, monkeypatch):
    monkeypatch.setattr(csv_reader, "MAX_ROWS", 3)
    _pose_rows(tmp_path / "long.csv", 5)
    with pytest.raises(csv_reader.InputError, match="rows: 4, more than the 3 allowed; split"):
        pose_csv.read_pose_csv(tmp_path / "long.csv")
    _pose_rows(tmp_path / "short.csv", 3)
    assert pose_csv.read_pose_csv(tmp_path / "short.csv")[0].shape == (3,)


def test_a_csv_larger_than_the_limit_is_refused_before_it_is_read(tmp_path, monkeypatch):
    _pose_rows(tmp_path / "big.csv", 3)
    size = (tmp_path / "big.csv").stat().st_size
    monkeypatch.setattr(csv_reader, "MAX_BYTES", size - 1)
    with pytest.raises(csv_reader.InputError, match=f"bytes: {size:,}, more than the {size - 1:,}"):
        sweep_plan.read_targets(tmp_path / "big.csv")


def test_resuming_another_commands_run_as_a_report_is_refused_by_name(tmp_path, capsys):
    """`simulate --all --resume` of a sweep's folder said `--all would change it`, and with
    the options matching would have written the report into the sweep's folder."""
    out = tmp_path / "sweep"
    _interrupted_gains(out, None, DEFINITION)
    capsys.readouterr()
    assert cli.main(["simulate", "--all", "--resume", str(out)]) == 2
    said = printed(capsys)
    assert f"--resume {out}: no simulate run to continue there" in said, said


def test_an_unreachable_pose_of_huge_values_is_named_without_an_overflow():
    """`np.round` of 1e308 mm overflowed: a raw RuntimeWarning before the message."""
    from hexjax.mechanism.kinematics import UnreachablePoseError, check_reachable
    from tests.helpers import default_geometry

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(UnreachablePoseError, match=r"= \[1e\+308, 0\.0, 0\.0"):
            check_reachable(default_geometry(), np.array([1e305, 0, 0, 0, 0, 0]))


def test_an_empty_base_config_is_named(tmp_path):
    from hexjax.config import ConfigError, load_case

    (tmp_path / "empty.yaml").write_text("")
    case = tmp_path / "case.yaml"
    case.write_text("base: empty.yaml\n")
    with pytest.raises(ConfigError, match=f"base config {tmp_path}/empty.yaml of case {case}: "):
        load_case(case)


def test_animating_a_folder_that_does_not_exist_names_it_as_the_run(tmp_path, capsys):
    """It was refused as `--out …/animation.gif: there is no folder …`, an option not given."""
    assert cli.main(["animate", str(tmp_path / "nope")]) == 2
    said = printed(capsys)
    assert f"{tmp_path / 'nope'}: no such folder; animate a plan or a simulate run" in said, said


def test_a_report_from_a_folder_without_the_cases_reaches_the_job(tmp_path, monkeypatch):
    """Saying which base --config replaces must not make a missing case fatal: the report
    names each case that did not run."""
    monkeypatch.chdir(tmp_path)  # no configs/cases/ here
    monkeypatch.setattr(simulate, "run_cases", lambda *a, **kw: _Reached.throw())
    with pytest.raises(_Reached):
        cli.main(["simulate", "--all", "--config", str(DEFAULT_CONFIG), "--out", "report"])


def test_the_resume_advice_for_a_folder_with_a_space_copies_as_one_argument(tmp_path):
    """`pass --resume /a/run 1 to continue it` split the folder in two when pasted."""
    out = tmp_path / "run 1"
    (out / "chunks").mkdir(parents=True)
    saved.save(out / "chunks" / "00000.npz", {"x": np.zeros(2)}, saved.fingerprint("sweep gains"))
    with pytest.raises(saved.InputError, match=f"pass --resume '{out}' to continue it"):
        with run_directory("sweep-gains", out, None, argv=["hexjax"]):
            pass
