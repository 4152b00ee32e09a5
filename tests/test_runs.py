"""Run directories: a finished run, an unfinished one's saved progress, or a folder of other
files, is kept unless forced (which clears that progress), an unfinished one can be resumed,
a folder has one writer at a time (a second refused, naming the first's pid; a killed one's
lock blocks nobody), and SIGTERM or Ctrl-C leaves `status: interrupted`, never `running`."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from hexjax.errors import InputError
from hexjax.files import saved
from hexjax.files.runs import LOCK, Terminated, read_manifest, resume_command, run_directory

ARGV = ["hexjax", "plan", "--config", "c.yaml", "--out", "OUT"]


def _run(path, **options):
    with run_directory("plan", path, None, argv=ARGV, **options) as out:
        return out


def _status(path) -> str:
    return json.loads((path / "manifest.json").read_text())["status"]


def test_a_finished_run_is_kept_unless_forced(tmp_path):
    _run(tmp_path)
    assert _status(tmp_path) == "ok"
    with pytest.raises(InputError) as info:
        _run(tmp_path)
    message = str(info.value)
    assert str(tmp_path) in message and "status ok" in message
    assert "--force to overwrite" in message and "--resume to continue" in message
    _run(tmp_path, force=True)
    assert _status(tmp_path) == "ok", "forced: written over"


def test_a_folder_of_other_files_is_kept_unless_forced(tmp_path):
    (tmp_path / "config.yaml").write_text("mine")
    with pytest.raises(InputError, match="a folder of other files, not a run"):
        _run(tmp_path)
    assert (tmp_path / "config.yaml").read_text() == "mine", "untouched"
    assert not (tmp_path / "manifest.json").exists()
    _run(tmp_path, force=True)
    assert _status(tmp_path) == "ok", "forced: the run written into it"


def test_an_unfinished_run_is_resumed_and_the_manifest_says_so(tmp_path):
    with pytest.raises(KeyboardInterrupt), run_directory("plan", tmp_path, None, argv=ARGV):
        raise KeyboardInterrupt
    manifest = read_manifest(tmp_path)
    assert (manifest["status"], manifest["signal"]) == ("interrupted", "SIGINT")
    with run_directory(
        "plan", tmp_path, None, argv=["hexjax", "plan", "--resume", "OUT"], resume=True
    ):
        pass
    manifest = read_manifest(tmp_path)
    assert manifest["status"] == "ok"
    assert manifest["command"] == ARGV, "the command it was started with, kept"
    assert manifest["resumed_with"] == ["hexjax", "plan", "--resume", "OUT"]
    assert manifest["resumes"]["status"] == "interrupted", "records what it continued"
    assert manifest["resumes"]["signal"] == "SIGINT"


def _interrupted_with(path, progress: str) -> None:
    """An interrupted run in `path` that saved `progress` ("checkpoint" or "chunks")."""
    with pytest.raises(KeyboardInterrupt), run_directory("plan", path, None, argv=ARGV):
        if progress == "chunks":
            (path / saved.CHUNKS).mkdir()
        name = saved.CHECKPOINT if progress == "checkpoint" else f"{saved.CHUNKS}/00000.npz"
        saved.save(path / name, {"x": np.zeros(2)}, saved.fingerprint("plan"))
        raise KeyboardInterrupt


@pytest.mark.parametrize("progress", ["checkpoint", "chunks"])
def test_a_new_run_into_saved_progress_is_refused_unless_forced_which_clears_it(tmp_path, progress):
    _interrupted_with(tmp_path, progress)
    with pytest.raises(InputError, match="saved progress of an unfinished run") as info:
        _run(tmp_path)
    assert "--resume" in str(info.value) and "--force" in str(info.value)
    assert _status(tmp_path) == "interrupted", "untouched"
    with run_directory("plan", tmp_path, None, argv=ARGV, force=True):
        assert saved.progress_in(tmp_path) == [], "forced: the old progress cleared"
    _interrupted_with(tmp_path / "again", progress)
    _run(tmp_path / "again", resume=True)  # a resume keeps it
    assert saved.progress_in(tmp_path / "again") != []


def test_a_second_writer_is_refused_naming_the_first_ones_pid(tmp_path):
    with run_directory("plan", tmp_path, None, argv=ARGV):
        assert (tmp_path / LOCK).read_text().strip() == str(os.getpid())
        for options in ({}, {"resume": True}):
            with pytest.raises(
                InputError, match=f"being written by another process .pid {os.getpid()}"
            ):
                _run(tmp_path, **options)
        assert _status(tmp_path) == "running", "the second writer wrote nothing"
    assert _status(tmp_path) == "ok"
    assert not (tmp_path / LOCK).exists(), "released and removed at the end"
    _run(tmp_path, force=True)


def test_resume_needs_a_run_and_excludes_force(tmp_path):
    with pytest.raises(InputError, match=r"--resume .*: no run to continue there"):
        _run(tmp_path / "empty", resume=True)
    with pytest.raises(InputError, match="exclude each other"):
        _run(tmp_path, force=True, resume=True)


def test_a_failure_is_recorded_with_its_error(tmp_path):
    with pytest.raises(RuntimeError), run_directory("plan", tmp_path, None, argv=ARGV):
        raise RuntimeError("boom")
    assert _status(tmp_path) == "failed: RuntimeError: boom"


_SLEEPER = """
import sys, time
from hexjax.files.runs import run_directory
with run_directory("plan", sys.argv[1], None, argv=["hexjax", "plan"]):
    print("ready", flush=True)
    time.sleep(60)
"""


def test_sigterm_from_outside_ends_the_run_as_interrupted(tmp_path):
    process = subprocess.Popen(
        [sys.executable, "-c", _SLEEPER, str(tmp_path)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert process.stdout.readline().strip() == "ready"
        assert _status(tmp_path) == "running"
        process.send_signal(signal.SIGTERM)
        process.wait(timeout=30)
    finally:
        process.kill()
    manifest = read_manifest(tmp_path)
    assert (manifest["status"], manifest["signal"]) == ("interrupted", "SIGTERM")
    assert manifest["wall_s"] < 30, "ended at once, not after its sleep"
    assert not (tmp_path / LOCK).exists(), "the lock released"


def test_another_process_holds_the_folder_until_it_ends_even_killed(tmp_path):
    process = subprocess.Popen(
        [sys.executable, "-c", _SLEEPER, str(tmp_path)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert process.stdout.readline().strip() == "ready"
        with pytest.raises(InputError, match=f"another process .pid {process.pid}.") as info:
            _run(tmp_path, resume=True)
        assert str(tmp_path) in str(info.value)
    finally:
        process.kill()  # SIGKILL: no handler runs, the lock file stays
        process.wait(timeout=30)
    assert (tmp_path / LOCK).exists(), "a stale lock file"
    _run(tmp_path, resume=True)  # which blocks nobody
    assert _status(tmp_path) == "ok"


def test_sigterm_raises_terminated_inside_and_the_previous_handler_returns(tmp_path):
    def mine(signum, frame):
        raise AssertionError("the run's handler should be in place")

    previous = signal.signal(signal.SIGTERM, mine)
    try:
        with pytest.raises(Terminated), run_directory("plan", tmp_path, None, argv=ARGV):
            signal.raise_signal(signal.SIGTERM)
            time.sleep(5)  # never reached: the handler raises first
        assert signal.getsignal(signal.SIGTERM) is mine, "restored after the run"
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert read_manifest(tmp_path)["signal"] == "SIGTERM"
    assert Terminated.exit_status == 143


@pytest.mark.parametrize(
    "command, expected",
    [
        (ARGV, "hexjax plan --config c.yaml --resume {dir}"),
        (["hexjax", "plan", "--out=OUT", "--force", "-n", "5"], "hexjax plan -n 5 --resume {dir}"),
        (["hexjax", "plan", "--resume", "OLD"], "hexjax plan --resume {dir}"),
        (["/x/hexjax/__main__.py", "simulate"], "python -m hexjax simulate --resume {dir}"),
    ],
)
def test_resume_command_replaces_the_run_options(tmp_path, command, expected):
    path = tmp_path / "a run"
    with run_directory("plan", path, None, argv=command):
        pass
    assert resume_command(path) == expected.format(dir=f"'{path}'"), "quoted for the shell"
    assert resume_command(tmp_path / "none") is None


def test_the_manifest_names_hexjaxs_own_release_and_tree(tmp_path):
    """The version is hexjax's; the commit is its own tree's HEAD, and none for a copy of the
    package inside another git repository (a site-packages in a user's project)."""
    import shutil

    import hexjax
    from hexjax.files.runs import environment
    from tests.helpers import ROOT

    recorded = environment()
    assert recorded["hexjax_version"] == hexjax.__version__
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True)
    if head.returncode == 0:  # a clone, not an exported tree
        assert recorded["git_commit"] == head.stdout.strip(), "this tree's HEAD"
    other = tmp_path / "project"
    shutil.copytree(ROOT / "hexjax", other / "site" / "hexjax")
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t", "-C", str(other)]
    subprocess.run([*git, "init", "-q"], check=True)
    subprocess.run([*git, "commit", "-q", "--allow-empty", "-m", "other"], check=True)
    script = "import hexjax, hexjax.files.runs as r; print(hexjax.__file__, r._git_commit())"
    printed = subprocess.run(
        [sys.executable, "-c", script],
        cwd=other / "site",
        env={"PATH": "/usr/bin:/bin", "HOME": str(tmp_path)},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert printed.returncode == 0, printed.stderr[-2000:]
    where, commit = printed.stdout.split()
    assert where.startswith(str(other)), "the copy was imported"
    assert commit == "None", "another repository's HEAD is not hexjax's commit"
