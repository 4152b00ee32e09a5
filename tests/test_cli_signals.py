"""`python -m hexjax` stopped by a signal: SIGINT exits 130, SIGTERM 143, the manifest ends
`status: interrupted`; an interrupted plan resumes to the front of an uninterrupted run.

Each test starts real subprocesses (compilations cached across them, see
hexjax.compilation_cache). Run on its own: `pytest -n 0 tests/test_cli_signals.py`.
"""

import contextlib
import json
import os
import shlex
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml
from numpy.testing import assert_array_equal

from tests.helpers import DEFAULT_CONFIG, ROOT
from tests.test_plan import TINY_PLANNER

TIMEOUT_S = 240
# Long enough that a signal sent once the run folder exists lands before the end.
LONGER_PLANNER = TINY_PLANNER | dict(n_iterations=40, checkpoint_every=2)


@contextlib.contextmanager
def _sigint_catchable():
    """A child inherits an ignored SIGINT (a shell's background job); let it see Ctrl-C."""
    previous = signal.getsignal(signal.SIGINT)
    if previous == signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        if previous == signal.SIG_IGN:
            signal.signal(signal.SIGINT, previous)


def _start(args: list[str]) -> subprocess.Popen:
    with _sigint_catchable():
        return subprocess.Popen(
            [sys.executable, "-m", "hexjax", *args],
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env=os.environ | {"COLUMNS": "200"},  # keep rich from wrapping the resume command
        )


def _finish(process: subprocess.Popen) -> tuple[int, str]:
    """Exit status and output of a process, killed after `TIMEOUT_S`."""
    try:
        output, _ = process.communicate(timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        process.kill()
        output, _ = process.communicate()
        pytest.fail(f"{process.args} ran past {TIMEOUT_S} s:\n{output}")
    return process.returncode, output


def _run(args: list[str]) -> tuple[int, str]:
    return _finish(_start(args))


def _signal_once_started(process: subprocess.Popen, out, signum, ready="manifest.json") -> None:
    """Send `signum` once `out/ready` exists (and a moment after, so the run is inside its run
    directory); fail if the process ends first or the file never comes."""
    deadline = time.monotonic() + TIMEOUT_S
    while not (out / ready).exists():
        if process.poll() is not None or time.monotonic() > deadline:
            process.kill()
            output, _ = process.communicate()
            pytest.fail(f"no {ready} before the end (exit {process.returncode}):\n{output}")
        time.sleep(0.02)
    time.sleep(0.5 if ready == "manifest.json" else 0.0)
    assert process.poll() is None, "the run ended before the signal: make it longer"
    process.send_signal(signum)


def _manifest(out) -> dict:
    return json.loads((out / "manifest.json").read_text())


def _pareto(out) -> np.ndarray:
    return np.loadtxt(out / "pareto.csv", delimiter=",", skiprows=1, ndmin=2)


@pytest.fixture
def longer_plan_config(tmp_path):
    data = yaml.safe_load(DEFAULT_CONFIG.read_text())
    data["planner"] = data.get("planner", {}) | LONGER_PLANNER
    path = tmp_path / "longer.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.timeout(400)
def test_sigint_stops_a_plan_and_its_resume_command_ends_on_the_same_front(
    longer_plan_config, tmp_path
):
    seed = "5"
    whole = tmp_path / "whole"
    status, output = _run(
        ["plan", "--config", str(longer_plan_config), "--seed", seed, "--out", str(whole)]
    )
    assert status in (0, 3), output

    out = tmp_path / "stopped"
    process = _start(
        ["plan", "--config", str(longer_plan_config), "--seed", seed, "--out", str(out)]
    )
    # Once a checkpoint is written: the resume continues from it, not from the start.
    _signal_once_started(process, out, signal.SIGINT, ready="checkpoint.npz")
    status, output = _finish(process)
    assert status == 130, f"exit {status}:\n{output}"
    manifest = _manifest(out)
    assert (manifest["status"], manifest["signal"]) == ("interrupted", "SIGINT"), manifest
    assert "Traceback" not in output, output
    hint = [line for line in output.splitlines() if line.startswith("resume with: ")]
    assert hint, f"no resume command printed:\n{output}"
    command = shlex.split(hint[-1].removeprefix("resume with: "))
    assert command[-2:] == ["--resume", str(out)], command
    assert "--out" not in command and "plan" in command, command
    assert (out / "checkpoint.npz").is_file(), "the checkpoint to resume from"
    status, output = _run(command[command.index("plan") :])  # after `hexjax` or `python -m hexjax`
    assert status in (0, 3), f"resumed: exit {status}:\n{output}"
    manifest = _manifest(out)
    assert manifest["status"] == "ok" and manifest["seed"] == int(seed), manifest
    assert manifest["resumes"]["status"] == "interrupted", manifest
    assert_array_equal(_pareto(out), _pareto(whole), err_msg="resumed front != uninterrupted")


@pytest.mark.timeout(400)
def test_sigterm_stops_a_simulation_with_status_interrupted(tmp_path):
    case = tmp_path / "long.yaml"
    base = os.path.relpath(DEFAULT_CONFIG, tmp_path)
    case.write_text(f"base: {base}\ntitle: long\nsimulation: {{duration_s: 10}}\n")
    out = tmp_path / "run"
    process = _start(["simulate", "--case", str(case), "--out", str(out)])
    _signal_once_started(process, out, signal.SIGTERM)
    status, output = _finish(process)
    assert status == 143, f"exit {status}:\n{output}"
    manifest = _manifest(out)
    assert (manifest["status"], manifest["signal"]) == ("interrupted", "SIGTERM"), manifest
    assert "Traceback" not in output, output
    assert not (out / "summary.json").exists(), "no summary of a run that did not finish"
