"""Every CLI command against a small run recorded before the redesign (issue 11).

Each command runs on a tiny budget and its numbers (summaries, CSVs, the MJCF) must equal
the recorded ones to `RTOL`, so a refactor that changes a result fails here. Record anew
(only for an intended change of results) with `python -m tests.test_golden_runs`.
"""

import json
import re
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from hexjax import cli

from .helpers import DEFAULT_CONFIG

GOLDEN = Path(__file__).resolve().parent / "golden"
RTOL = 1e-9
ATOL = 1e-12  # numbers that are zero up to rounding
# Recorded before the low-fidelity search and the polish: the search at full fidelity, without
# polish, reproduces it.
TINY_PLANNER = dict(
    n_particles=8,
    n_repository=8,
    n_iterations=4,
    n_samples=32,
    checkpoint_every=2,
    fidelity="full",
    polish=False,
    interval_s=[0.05, 1.0],  # the box it was recorded in (the default's lower bound is 0.01 s)
)
# Seconds and other figures of the machine, not of the computation.
UNRECORDED = {"wall_s", "compile_s", "run_s"}
# Recorded file name -> (command, file of its run directory).
OUTPUTS = {
    "workspace_summary.json": ("workspace", "summary.json"),
    "hexapod.xml": ("export-mjcf", "hexapod.xml"),
    "plan_summary.json": ("plan", "summary.json"),
    "plan_pareto.csv": ("plan", "pareto.csv"),
    "plan_trajectory.csv": ("plan", "trajectory.csv"),
    "simulate_summary.json": ("simulate", "summary.json"),
    "simulate_trajectory.csv": ("simulate", "trajectory.csv"),
}


def run_commands(root: Path) -> dict[str, Path]:
    """Run each command into `root/<command>`; returns command -> run directory."""
    data = yaml.safe_load(DEFAULT_CONFIG.read_text())
    data["planner"] = data.get("planner", {}) | TINY_PLANNER
    config = root / "small.yaml"
    config.write_text(yaml.safe_dump(data))
    commands = {
        "workspace": ["workspace", "--samples", "20000"],
        "export-mjcf": ["export-mjcf"],
        "plan": ["plan", "--seed", "3"],
        "simulate": ["simulate", "--case", str(GOLDEN / "case-short.yaml"), "--seed", "5"],
    }
    dirs = {}
    for name, argv in commands.items():
        dirs[name] = root / name
        status = cli.main([*argv, "--config", str(config), "--out", str(dirs[name])])
        assert status == 0, f"hexjax {' '.join(argv)} exited {status}"
    return dirs


def _numbers(text: str) -> np.ndarray:
    return np.array([float(v) for v in re.findall(r"-?\d+\.?\d*(?:[eE][-+]?\d+)?", text)])


def _compare(path: str, got, want) -> list[str]:
    """Differences between two JSON values: numbers to RTOL, everything else exactly."""
    if isinstance(want, dict):
        if set(got) != set(want):
            return [f"{path}: keys {sorted(set(got) ^ set(want))} differ"]
        keys = [k for k in want if k not in UNRECORDED]
        return [d for k in keys for d in _compare(f"{path}.{k}", got[k], want[k])]
    if isinstance(want, list):
        if len(got) != len(want):
            return [f"{path}: length {len(got)} != {len(want)}"]
        pairs = enumerate(zip(got, want, strict=True))
        return [d for i, (g, w) in pairs for d in _compare(f"{path}[{i}]", g, w)]
    if isinstance(want, float) and isinstance(got, (int, float)):
        ok = np.isclose(got, want, rtol=RTOL, atol=ATOL, equal_nan=True)
        return [] if ok else [f"{path}: {got!r} != recorded {want!r}"]
    return [] if got == want else [f"{path}: {got!r} != recorded {want!r}"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    return run_commands(tmp_path_factory.mktemp("golden"))


@pytest.mark.parametrize("recorded", sorted(OUTPUTS))
def test_output_equals_the_recorded_run(runs, recorded):
    command, name = OUTPUTS[recorded]
    got, want = (runs[command] / name).read_text(), (GOLDEN / recorded).read_text()
    if recorded.endswith(".json"):
        problems = _compare(recorded, json.loads(got), json.loads(want))
        assert not problems, "\n".join(problems[:20])
    else:
        got_numbers, want_numbers = _numbers(got), _numbers(want)
        assert got_numbers.shape == want_numbers.shape, f"{recorded}: a different layout"
        np.testing.assert_allclose(got_numbers, want_numbers, rtol=RTOL, atol=ATOL)
        assert re.sub(r"[-\d.eE+]+", "#", got) == re.sub(r"[-\d.eE+]+", "#", want), recorded


if __name__ == "__main__":  # record: python -m tests.test_golden_runs
    import tempfile

    import jax

    jax.config.update("jax_enable_x64", True)
    jax.config.update("jax_num_cpu_devices", 2)
    with tempfile.TemporaryDirectory() as tmp:
        dirs = run_commands(Path(tmp))
        for recorded, (command, name) in OUTPUTS.items():
            shutil.copy(dirs[command] / name, GOLDEN / recorded)
    sys.exit(0)
