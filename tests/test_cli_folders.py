"""The command line checks before it computes: a run folder holding another run's progress, a
`--tuned` file, an animation's folder, a run folder it cannot write, the JAX platform asked for
— each refused with exit 2 and one message, before any work and before a run folder is made.
The jobs are stand-ins that fail if reached where they must not be: no test here compiles.

Run on its own: `pytest -n 0 tests/test_cli_folders.py`.
"""

import os
from pathlib import Path

import numpy as np
import pytest

from hexjax import cli
from hexjax.errors import InputError
from hexjax.files import saved
from hexjax.files.runs import read_manifest, run_directory
from hexjax.jobs import sweep, sweep_gains
from hexjax.viz import animation
from tests.animation_runs import write_plan_run
from tests.helpers import DEFAULT_CONFIG, printed
from tests.subprocesses import finish, start

GRID = ["sweep", "gains", "--param", "kp_rate=0.05:0.2:2"]


class _Reached(Exception):
    """Raised in place of a job: the command got to it."""


@pytest.fixture
def gains_job(monkeypatch):
    """`hexjax.jobs.sweep_gains.run` records the saved progress of its folder, then raises
    `_Reached`; XLA_FLAGS restored after the test."""
    monkeypatch.setenv("XLA_FLAGS", os.environ.get("XLA_FLAGS", ""))
    found = []

    def reached(config, out, definition, **kwargs):
        found.append(saved.progress_in(out))
        raise _Reached

    monkeypatch.setattr(sweep_gains, "run", reached)
    return found


def _interrupted_sweep(out: Path) -> None:
    """An interrupted `sweep gains` over another axis, its first chunk saved."""
    argv = ["hexjax", "sweep", "gains", "--param", "kd_rate=0.001:0.1:4", "--out", str(out)]
    with pytest.raises(KeyboardInterrupt), run_directory("sweep-gains", out, None, argv=argv):
        (out / "chunks").mkdir()
        rows = {"worst_rmse_mm": np.array([0.30, 0.31])}
        saved.save(out / "chunks" / "00000.npz", rows, saved.fingerprint("sweep gains"))
        raise KeyboardInterrupt


def test_another_sweep_into_an_unfinished_sweeps_folder_is_refused_unless_forced(
    tmp_path, gains_job, capsys
):
    """The issue's case: a different sweep started into the folder of an interrupted one,
    without --resume, took the old sweep's chunk as its own first row."""
    out = tmp_path / "run"
    _interrupted_sweep(out)
    capsys.readouterr()
    assert cli.main([*GRID, "--out", str(out)]) == 2
    said = printed(capsys)
    assert f"--out {out} holds the saved progress of an unfinished run" in said, said
    assert gains_job == [], "refused before the job"
    assert read_manifest(out)["status"] == "interrupted", "the old run untouched"
    with pytest.raises(_Reached):
        cli.main([*GRID, "--out", str(out), "--force"])
    assert gains_job == [[]], "--force cleared the old chunks before the job"


def test_a_missing_tuned_file_is_refused_before_the_run_folder(tmp_path, gains_job, capsys):
    out, missing = tmp_path / "run", tmp_path / "missing.yaml"
    assert cli.main([*GRID, "--tuned", str(missing), "--out", str(out)]) == 2
    said = printed(capsys)
    assert f"cannot read tuned parameters {missing}" in said, said
    assert not out.exists(), "no run folder, so none left unfinishable"
    assert gains_job == []


def test_a_tuned_file_of_bad_values_is_refused_before_the_run_folder(tmp_path, gains_job, capsys):
    """It was read after the whole grid, its refusal not naming it."""
    out, tuned = tmp_path / "run", tmp_path / "tuned.yaml"
    tuned.write_text("control:\n  kp_rate: -1.0\n")
    assert cli.main([*GRID, "--tuned", str(tuned), "--out", str(out)]) == 2
    said = printed(capsys)
    assert f"tuned parameters {tuned}: " in said and "control.kp_rate" in said, said
    assert not out.exists() and gains_job == []


def test_a_tuned_file_gives_the_config_with_its_values(config, tmp_path):
    tuned = tmp_path / "tuned.yaml"
    tuned.write_text("control:\n  kp_rate: 0.25\n")
    assert sweep_gains.read_tuned(str(tuned), config).control.kp_rate == 0.25
    assert sweep_gains.read_tuned(None, config) is None


def test_a_tuning_without_training_cases_is_refused_by_name(tmp_path, capsys):
    config = tmp_path / "c.yaml"
    config.write_text(Path(DEFAULT_CONFIG).read_text() + "\ntune:\n  training: []\n")
    assert cli.main(["tune", "--config", str(config), "--out", str(tmp_path / "run")]) == 2
    assert "tune.training" in printed(capsys)
    assert not (tmp_path / "run").exists()


def test_the_gains_job_reads_its_tuned_file_before_any_cell(config, tmp_path, monkeypatch):
    """A resumed sweep whose --tuned file went missing stops before computing, not after."""

    def computed(*args, **kwargs):
        raise AssertionError("a cell was computed")

    monkeypatch.setattr(sweep, "run_chunks", computed)
    definition = {"params": ["kp_rate=0.05:0.2:2"], "tuned": str(tmp_path / "gone.yaml")}
    with pytest.raises(InputError, match="gone.yaml"):
        sweep_gains.run(config, tmp_path, definition | {"seed": 0, "chunk": 2})


def test_animate_into_a_missing_folder_is_refused_before_rendering(tmp_path, monkeypatch, capsys):
    def rendered(*args, **kwargs):
        raise AssertionError("a frame was rendered")

    monkeypatch.setattr(animation, "frames", rendered)
    run = write_plan_run(tmp_path / "plan")
    out = tmp_path / "nodir" / "x.gif"
    argv = ["animate", str(run), "--out", str(out), "--renderer", "matplotlib"]
    assert cli.main(argv) == 2
    said = printed(capsys)
    assert f"there is no folder {out.parent}" in said, said


def _unwritable_folder(tmp_path: Path) -> tuple[Path, list[str]]:
    """A folder this process cannot write, and the options a run needs to try it: a folder
    made read-only, or, for root (whom permissions do not stop), sysfs's (with --force, as
    it holds files)."""
    if os.geteuid() != 0:
        folder = tmp_path / "read-only"
        folder.mkdir(mode=0o555)
        return folder, []
    folder = Path("/sys/kernel")
    if not folder.is_dir():
        pytest.skip("no folder that root cannot write")
    return folder, ["--force"]


def test_export_into_an_unwritable_folder_exits_2_with_a_message(tmp_path, capsys):
    folder, options = _unwritable_folder(tmp_path)
    assert cli.main(["export-mjcf", "--out", str(folder), *options]) == 2
    said = printed(capsys)
    assert f"cannot write into the run folder {folder}" in said, said


@pytest.mark.parametrize(
    "platform, verb",
    [("gpu", ["export-mjcf"]), ("cuda", ["plan", "--particles", "4", "--iterations", "1"])],
)
def test_a_jax_platform_this_machine_lacks_exits_2_before_the_run_folder(
    platform, verb, tmp_path, monkeypatch
):
    """`plan` computes before it makes its folder, `export-mjcf` not: both refused first."""
    import jax

    if any(device.platform != "cpu" for device in jax.devices()):
        pytest.skip("a machine with an accelerator")
    monkeypatch.setenv("JAX_PLATFORMS", platform)
    out = tmp_path / "run"
    status, output = finish(start([*verb, "--out", str(out)]))
    said = " ".join(output.split())
    assert status == 2, output[-3000:]
    assert f"JAX_PLATFORMS={platform}: that platform cannot start" in said, said
    assert "the platforms here: cpu" in said, said
    assert "Traceback" not in output
    assert not out.exists(), "no stray run folder"
