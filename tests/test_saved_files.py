"""Files a user gives or a run saved, read defensively: YAML (configs, cases, tuned
parameters) and CSV (`--targets`, `--reference`, a run's `trajectory.csv`). An alias bomb, a
huge file, a key written twice, a byte-order mark, an extra or a missing cell: each a named
error (or read right), never a traceback, a runaway or a silent change; by property, a file
truncated or with bytes flipped is read as it was or refused by name. No compilation.

Run on its own: `pytest -n 0 tests/test_saved_files.py`.
"""

import time

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hexjax.config import load_case, load_config, parse_config
from hexjax.errors import QUOTE_LIMIT, ConfigError, InputError, quoted
from hexjax.files.pose_csv import read_pose_csv
from hexjax.files.yaml_loader import MAX_BYTES, MAX_NODES, read_yaml
from hexjax.jobs import animate, sweep_plan
from hexjax.jobs import simulate as simulate_job
from tests.helpers import DEFAULT_CONFIG

THESIS_TEXT = DEFAULT_CONFIG.read_text()
THESIS = yaml.safe_load(THESIS_TEXT)


# --- YAML ------------------------------------------------------------------------------


def _alias_bomb(levels: int = 9) -> str:
    """A config whose `geometry.rod_length_mm` nests `levels` lists of ten aliases: 10^levels
    numbers from a few hundred bytes."""
    lines = ["anchors:", "  - &l0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    lines += [f"  - &l{i} [{', '.join([f'*l{i - 1}'] * 10)}]" for i in range(1, levels)]
    config = THESIS_TEXT.replace("rod_length_mm: 910.941", f"rod_length_mm: *l{levels - 1}")
    return "\n".join(lines) + "\n" + config


def test_an_alias_bomb_in_a_field_is_refused_at_once(tmp_path):
    path = tmp_path / "bomb.yaml"
    path.write_text(_alias_bomb())
    start = time.perf_counter()
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert time.perf_counter() - start < 5, "refused before the value is expanded"
    message = str(info.value)
    assert str(path) in message and f"{MAX_NODES:,}" in message, message
    assert len(message) < 500, message


def test_a_file_over_the_size_limit_is_refused_naming_the_limit(tmp_path):
    path = tmp_path / "big.yaml"
    numbers = ", ".join(["910.941"] * (MAX_BYTES // 8))
    path.write_text(THESIS_TEXT.replace("rod_length_mm: 910.941", f"rod_length_mm: [{numbers}]"))
    with pytest.raises(ConfigError, match=f"larger than {MAX_BYTES:,} bytes") as info:
        load_config(path)
    assert len(str(info.value)) < 500


def test_a_long_value_is_quoted_short_in_a_validation_message():
    data = yaml.safe_load(THESIS_TEXT)
    data["geometry"]["rod_length_mm"] = [1.0] * 50_000
    data["servo"]["model"] = {"x" * 1_000_000: 1}
    with pytest.raises(ConfigError) as info:
        parse_config(data)
    message = str(info.value)
    assert "geometry.rod_length_mm = [1.0, 1.0" in message and "(50,000 items)" in message
    assert len(message) < 4 * QUOTE_LIMIT + 200, message


def test_quoting_a_value_of_shared_nested_lists_costs_nothing():
    value = [1.0] * 10
    for _ in range(9):  # 10^10 numbers, as an alias bomb builds them
        value = [value] * 10
    start = time.perf_counter()
    text = quoted(value)
    assert time.perf_counter() - start < 1
    assert len(text) <= QUOTE_LIMIT + 20, text
    assert quoted("x" * 300).endswith("' (300 characters)")


def _twice(text: str, after: str, line: str) -> str:
    """`text` with `line` inserted after the line holding `after`."""
    head, sep, tail = text.partition(after)
    first, newline, rest = tail.partition("\n")
    return head + sep + first + newline + line + "\n" + rest


def test_a_key_written_twice_in_a_config_is_refused_with_its_lines(tmp_path):
    path = tmp_path / "twice.yaml"
    path.write_text(_twice(THESIS_TEXT, "rod_length_mm: 910.941", "  rod_length_mm: 900"))
    lines = path.read_text().splitlines()
    first = lines.index("  rod_length_mm: 910.941             # s, joint centre to joint centre")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    expected = f"key 'rod_length_mm' written twice in one mapping, on line {first + 1} and on "
    assert expected + f"line {first + 2}" in str(info.value), str(info.value)


def test_a_key_written_twice_in_a_case_or_tuned_file_is_refused(tmp_path):
    case = tmp_path / "case.yaml"
    case.write_text(f"base: {DEFAULT_CONFIG}\ncontrol:\n  kp_rate: 1\n  kp_rate: 2\n")
    with pytest.raises(ConfigError, match="cannot read case .*'kp_rate' written twice"):
        load_case(case)
    tuned = tmp_path / "tuned.yaml"
    tuned.write_text("control:\n  kd_rate: 0.1\ncontrol:\n  kd_rate: 0.2\n")
    with pytest.raises(ConfigError, match="'control' written twice .* line 1 and on line 3"):
        simulate_job.configure(DEFAULT_CONFIG, controller_params=tuned)


def test_a_merge_key_may_be_overridden_and_the_config_loads_as_before(tmp_path):
    path = tmp_path / "merge.yaml"
    path.write_text("base: &b {x: 1, y: 2}\nother:\n  <<: *b\n  x: 5\n")
    assert read_yaml(path) == {"base": {"x": 1, "y": 2}, "other": {"x": 5, "y": 2}}
    assert read_yaml(DEFAULT_CONFIG) == THESIS


# --- CSV -------------------------------------------------------------------------------

POSES = (
    "t,x,y,z,roll,pitch,yaw,q1\n0,0,0,0,0,0,0,9\n0.5,0.01,0,0,0,0,0.02,9\n1,0.02,0,0,0,0,0.04,9\n"
)
TARGETS = "x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg\n10,20,0,0,0,5\n-10,0,0,0,1,0\n"


def test_a_byte_order_mark_is_read_as_spreadsheets_write_it(tmp_path):
    bom = b"\xef\xbb\xbf"
    (tmp_path / "targets.csv").write_bytes(bom + TARGETS.encode())
    targets = sweep_plan.read_targets(tmp_path / "targets.csv")
    assert targets == [[10, 20, 0, 0, 0, 5], [-10, 0, 0, 0, 1, 0]]
    (tmp_path / "poses.csv").write_bytes(bom + POSES.encode())
    times, _ = read_pose_csv(tmp_path / "poses.csv")
    np.testing.assert_array_equal(times, [0, 0.5, 1])


def test_an_extra_cell_is_refused_naming_its_line(tmp_path):
    path = tmp_path / "targets.csv"
    path.write_text(TARGETS + "1,2,3,4,5,6,7\n")
    with pytest.raises(InputError, match=r"targets\.csv, line 4: 7 cells, the header 6; more"):
        sweep_plan.read_targets(path)


def test_a_trajectory_cut_mid_row_is_refused_naming_file_and_line(tmp_path):
    (tmp_path / "trajectory.csv").write_text(POSES[:-4])  # the last row loses its q1
    with pytest.raises(InputError, match=r"trajectory\.csv, line 4: 7 cells, the header 8; f"):
        animate.read_motion(tmp_path)


def test_a_column_named_twice_is_refused(tmp_path):
    path = tmp_path / "poses.csv"
    path.write_text(POSES.replace("q1", "x"))
    with pytest.raises(InputError, match="names column.* x twice"):
        read_pose_csv(path)


# --- by property: truncated, bit-flipped, garbage ---------------------------------------


def _corruptions(n: int):
    """Hypothesis's settings of a property over `n` corrupted files (tmp_path reused)."""
    return settings(
        max_examples=n, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
    )


def _corrupt(data: bytes, draw) -> tuple[bytes, bool]:
    """`data` truncated at a drawn offset, or with drawn bytes flipped, or replaced by garbage;
    and whether it was only truncated."""
    how = draw(st.sampled_from(["truncate", "flip", "garbage"]))
    if how == "truncate":
        return data[: draw(st.integers(0, len(data) - 1))], True
    if how == "garbage":
        return draw(st.binary(max_size=200)), False
    out = bytearray(data)
    for _ in range(draw(st.integers(1, 4))):
        out[draw(st.integers(0, len(out) - 1))] ^= 1 << draw(st.integers(0, 7))
    return bytes(out), False


@_corruptions(150)
@given(data=st.data())
def test_a_corrupted_pose_csv_is_read_as_it_was_or_refused(tmp_path, data):
    times, poses = read_pose_csv(_write(tmp_path / "good.csv", POSES.encode()))
    corrupted, truncated = _corrupt(POSES.encode(), data.draw)
    try:
        got_t, got_poses = read_pose_csv(_write(tmp_path / "bad.csv", corrupted))
    except InputError:
        return
    assert np.all(np.isfinite(got_poses)) and np.all(np.diff(got_t) > 0)
    if truncated:  # a whole-row prefix, the last row's last pose cell perhaps cut short
        n = len(got_t)
        np.testing.assert_array_equal(got_t, times[:n])
        np.testing.assert_array_equal(got_poses[: n - 1], poses[: n - 1])


@_corruptions(150)
@given(data=st.data())
def test_a_corrupted_targets_csv_is_read_as_it_was_or_refused(tmp_path, data):
    corrupted, truncated = _corrupt(TARGETS.encode(), data.draw)
    try:
        targets = sweep_plan.read_targets(_write(tmp_path / "bad.csv", corrupted))
    except InputError:
        return
    assert np.all(np.isfinite(targets))
    if truncated:
        good = sweep_plan.read_targets(_write(tmp_path / "good.csv", TARGETS.encode()))
        assert targets[:-1] == good[: len(targets) - 1]


@_corruptions(100)
@given(data=st.data())
def test_a_corrupted_config_is_read_as_it_was_or_refused(tmp_path, data):
    corrupted, _ = _corrupt(THESIS_TEXT.encode(), data.draw)
    try:
        load_config(_write(tmp_path / "bad.yaml", corrupted))
    except ConfigError:
        pass  # every other exception fails the test


def _write(path, data: bytes):
    path.write_bytes(data)
    return path
