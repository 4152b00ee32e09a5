"""`python -m hexjax` in a subprocess, signals sent to it once its run has started, and a test
run in a pytest process of its own on XLA:CPU's default fusion emitters.

The subprocess gets this process's device count, so that the programs this process compiled
(and left in the compilation and program caches, see hexjax.runtime.compilation_cache and
hexjax.runtime.program_cache) serve it: their cache keys hold the count.
"""

import contextlib
import functools
import json
import os
import signal
import subprocess
import sys
import time

import jax
import pytest

from hexjax.runtime.xla_cpu import OLDER_EMITTERS
from tests.helpers import ROOT

TIMEOUT_S = 240
# The environment variable that keeps the suite's older-emitters flag (tests/conftest.py,
# `hexjax.runtime.xla_cpu.OLDER_EMITTERS`) out of a process.
DEFAULT_EMITTERS = "HEXJAX_TEST_DEFAULT_EMITTERS"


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


def start(args: list[str]) -> subprocess.Popen:
    """`python -m hexjax ARGS` from the repository root, stdout and stderr piped together."""
    with _sigint_catchable():
        return subprocess.Popen(
            [sys.executable, "-m", "hexjax", *args],
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            # Rich must not wrap the resume command.
            env=os.environ | {"COLUMNS": "200", "JAX_NUM_CPU_DEVICES": str(jax.device_count())},
        )


def finish(process: subprocess.Popen) -> tuple[int, str]:
    """Exit status and output of a process, killed after `TIMEOUT_S`."""
    try:
        output, _ = process.communicate(timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        process.kill()
        output, _ = process.communicate()
        pytest.fail(f"{process.args} ran past {TIMEOUT_S} s:\n{output}")
    return process.returncode, output


def signal_once_started(process: subprocess.Popen, out, signum, ready="manifest.json") -> None:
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


def manifest(out) -> dict:
    """The manifest.json of the run folder `out`."""
    return json.loads((out / "manifest.json").read_text())


def default_emitter_flags() -> str:
    """This process's XLA_FLAGS without the suite's older-emitters flag."""
    return os.environ.get("XLA_FLAGS", "").replace(OLDER_EMITTERS.setting, "")


def on_default_emitters(test):
    """Runs a fixture-free `test` in a pytest process of its own on XLA:CPU's default fusion
    emitters: for bit-for-bit comparisons, which the suite's older emitters break by one
    rounding (tests/conftest.py). In that process the test runs as written."""

    @functools.wraps(test)
    def in_its_own_process():
        if os.environ.get(DEFAULT_EMITTERS):
            return test()
        node = f"{test.__module__.replace('.', '/')}.py::{test.__name__}"
        result = subprocess.run(
            [sys.executable, "-m", "pytest", "-q", "-n", "0", "-p", "no:cacheprovider", node],
            cwd=ROOT,
            env=os.environ | {DEFAULT_EMITTERS: "1", "XLA_FLAGS": default_emitter_flags()},
            capture_output=True,
            text=True,
            timeout=TIMEOUT_S,
        )
        assert result.returncode == 0, f"{node} on the default emitters:\n{result.stdout[-4000:]}"

    return in_its_own_process
