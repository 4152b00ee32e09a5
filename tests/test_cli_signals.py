"""`python -m hexjax` stopped by a signal: SIGTERM exits 143, the manifest ends
`status: interrupted` (SIGINT, 130, and the resume it prints: tests/test_plan.py, beside the
plan runs whose compiled programs it shares); the resume hint prints its command as it is. Run
on its own:
`pytest -n 0 tests/test_cli_signals.py`.
"""

import os
import signal
from types import SimpleNamespace

import pytest

from hexjax import cli
from hexjax.files.runs import resume_command, run_directory
from tests.helpers import DEFAULT_CONFIG, printed
from tests.subprocesses import finish, manifest, signal_once_started, start


@pytest.mark.timeout(400)
def test_sigterm_stops_a_simulation_with_status_interrupted(tmp_path):
    case = tmp_path / "long.yaml"
    base = os.path.relpath(DEFAULT_CONFIG, tmp_path)
    case.write_text(f"base: {base}\ntitle: long\nsimulation: {{duration_s: 10}}\n")
    out = tmp_path / "run"
    process = start(["simulate", "--case", str(case), "--out", str(out)])
    signal_once_started(process, out, signal.SIGTERM)
    status, output = finish(process)
    assert status == 143, f"exit {status}:\n{output}"
    recorded = manifest(out)
    assert (recorded["status"], recorded["signal"]) == ("interrupted", "SIGTERM"), recorded
    assert "Traceback" not in output, output
    assert not (out / "summary.json").exists(), "no summary of a run that did not finish"


def test_the_resume_hint_prints_its_command_as_it_is(tmp_path, capsys):
    out = tmp_path / "sweep [1]"
    argv = ["hexjax", "sweep", "plan", "--grid", "x_mm=-100:100:9", "--out", str(out)]
    started = run_directory("sweep-plan", out, None, seed=0, argv=argv)
    with pytest.raises(KeyboardInterrupt), started:
        raise KeyboardInterrupt
    cli._print_resume_hint(SimpleNamespace(verb="sweep-plan", out_dir=out))
    hint = printed(capsys)
    assert hint == f"resume with: {resume_command(out)}", "no markup, no emoji codes"
    assert "x_mm=-100:100:9" in hint and "sweep [1]" in hint
