"""Pose references from CSV: every bad file is one InputError naming file, line and column."""

import numpy as np
import pytest

from hexjax.control.reference import interpolate_poses
from hexjax.errors import InputError
from hexjax.files.pose_csv import read_pose_csv

HEADER = "t,x,y,z,roll,pitch,yaw,q1"
ROWS = ["0,0,0,0,0,0,0,9", "0.5,0.01,0,0,0,0,0.02,9", "1.0,0.02,0,0,0,0,0.04,9"]


def _csv(tmp_path, lines):
    path = tmp_path / "poses.csv"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_a_good_file_gives_times_and_poses(tmp_path):
    times, poses = read_pose_csv(_csv(tmp_path, [HEADER, *ROWS]))
    np.testing.assert_array_equal(times, [0.0, 0.5, 1.0])
    np.testing.assert_array_equal(poses[:, [0, 5]], [[0, 0], [0.01, 0.02], [0.02, 0.04]])
    assert poses.shape == (3, 6), "other columns ignored"


@pytest.mark.parametrize(
    "line, cell, shown",
    [
        ("0.5,0.01,0,nan,0,0,0.02,9", "z", "'nan'"),
        ("0.5,0.01,0,0,inf,0,0.02,9", "roll", "'inf'"),
        ("0.5,0.01,0,0,0,abc,0.02,9", "pitch", "'abc'"),
        ("0.5,0.01,0,0,0,0,,9", "yaw", "''"),
    ],
)
def test_a_value_that_is_not_a_finite_number_is_named(tmp_path, line, cell, shown):
    path = _csv(tmp_path, [HEADER, ROWS[0], line, ROWS[2]])
    expected = f"{path}, line 3, column {cell}: {shown} is not a finite number"
    with pytest.raises(InputError) as info:
        read_pose_csv(path)
    assert str(info.value) == expected


def test_a_missing_column_is_named_with_what_is_needed(tmp_path):
    path = _csv(tmp_path, ["t,x,y,z,roll,pitch", "0,0,0,0,0,0", "1,0,0,0,0,0"])
    with pytest.raises(
        InputError, match=r"poses\.csv: missing column yaw; .* needs the columns t, x"
    ):
        read_pose_csv(path)
    path = _csv(tmp_path, [])
    with pytest.raises(InputError, match=r"poses\.csv: empty, no header"):
        read_pose_csv(path)


@pytest.mark.parametrize("rows", [[], ROWS[:1]])
def test_a_reference_needs_two_rows(tmp_path, rows):
    with pytest.raises(InputError, match=rf"{len(rows)} data row\(s\); .* needs two or more"):
        read_pose_csv(_csv(tmp_path, [HEADER, *rows]))


@pytest.mark.parametrize("t", ["0.5", "0.25"])
def test_times_must_increase_strictly(tmp_path, t):
    path = _csv(tmp_path, [HEADER, *ROWS[:2], f"{t},0,0,0,0,0,0,9"])
    expected = rf"line 4, column t: t = {t} s does not follow t = 0\.5 s .* increase strictly"
    with pytest.raises(InputError, match=expected):
        read_pose_csv(path)


def test_an_unreadable_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="cannot read pose reference"):
        read_pose_csv(tmp_path / "absent.csv")
    (tmp_path / "binary.csv").write_bytes(b"\xff\xfe\x00t,x")
    with pytest.raises(InputError, match="cannot read pose reference"):
        read_pose_csv(tmp_path / "binary.csv")


def test_interpolation_checks_its_samples_and_holds_the_last_pose():
    poses = np.arange(18.0).reshape(3, 6)
    with pytest.raises(InputError, match=r"sample 3 \(1-based\) at t = 1 s follows t = 1 s"):
        interpolate_poses(np.array([0.0, 1.0, 1.0]), poses, np.array([0.0]))
    with pytest.raises(InputError, match="pose samples start at t = 0.5 s"):
        interpolate_poses(np.array([0.5, 1.0, 2.0]), poses, np.array([0.0]))
    pose, pose_dot, pose_ddot = interpolate_poses(
        np.array([0.0, 1.0, 2.0]), poses, np.array([2.0, 3.0])
    )
    np.testing.assert_allclose(pose, [poses[-1], poses[-1]], err_msg="held at the last pose")
    np.testing.assert_array_equal(pose_dot[1], 0.0, err_msg="at rest after the end")
    np.testing.assert_array_equal(pose_ddot[1], 0.0)
