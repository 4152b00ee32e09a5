"""Sizes checked before work: a gain grid's cells, a sweep's problems and seeds, an
animation's frames, a closed loop's steps and memory. Each refused at once with exit status 2
and a message naming the size and how to split the work, before any run folder, any row or
any compilation.

Run on its own: `pytest -n 0 tests/test_size_guards.py`.
"""

import time

import pytest

from hexjax import cli
from tests.helpers import printed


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
    assert "the cases' sensor noises use the seeds" in message, message
