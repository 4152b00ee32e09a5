"""Recordings for `hexjax identify` read from CSV: the columns, units, and each bad input named."""

import numpy as np
import pytest

from hexjax.errors import InputError
from hexjax.files.recording_csv import read_recording

DT = 1e-3
ROWS = 5


def write(tmp_path, header, rows, name="rec.csv"):
    path = tmp_path / name
    lines = [",".join(header)] + [",".join(f"{v:.12g}" for v in row) for row in rows]
    path.write_text("\ufeff" + "\n".join(lines) + "\n")  # a spreadsheet's byte-order mark
    return path


def table(columns, seed=0):
    rng = np.random.default_rng(seed)
    data = rng.normal(size=(ROWS, len(columns)))
    data[:, 0] = np.arange(ROWS) * DT
    return data


Q = [f"q{i}" for i in range(1, 7)]
TAU = [f"tau{i}" for i in range(1, 7)]
POSE = ["x", "y", "z", "roll", "pitch", "yaw"]


def test_angles_torques_and_pose_are_read_in_si(tmp_path):
    header = ["t", *Q, *TAU, *POSE, "extra"]
    data = table(header)
    rec, dt = read_recording(write(tmp_path, header, data))
    np.testing.assert_allclose(dt, DT, rtol=1e-9)
    np.testing.assert_allclose(rec.q, data[:, 1:7], rtol=1e-11)
    np.testing.assert_allclose(rec.tau, data[:, 7:13], rtol=1e-11)
    np.testing.assert_allclose(rec.pose, data[:, 13:19], rtol=1e-11)


def test_the_reference_pose_is_read_where_the_file_has_it(tmp_path):
    """`x_des … yaw_des`, a simulate run's desired pose, as the recording's reference."""
    desired = [f"{c}_des" for c in POSE]
    header = ["t", *Q, *TAU, *desired, *POSE]
    data = table(header)
    rec, _ = read_recording(write(tmp_path, header, data))
    np.testing.assert_allclose(rec.reference, data[:, 13:19], rtol=1e-11, err_msg="reference")
    np.testing.assert_allclose(rec.pose, data[:, 19:25], rtol=1e-11, err_msg="pose")
    assert (
        read_recording(write(tmp_path, header[:13], data[:, :13], "bare.csv"))[0].reference is None
    )


def test_a_simulate_runs_encoder_columns_are_the_measured_angles(tmp_path):
    """`q_enc1…6` (the encoders' reading) over `q1…6` (the plant's true angles); no pose."""
    enc = [f"q_enc{i}" for i in range(1, 7)]
    header = ["t", *Q, *TAU, *enc]
    data = table(header)
    rec, _ = read_recording(write(tmp_path, header, data))
    np.testing.assert_allclose(rec.q, data[:, 13:19], rtol=1e-11)
    assert rec.pose is None


def test_angles_in_degrees(tmp_path):
    header = ["t", *(f"{q}_deg" for q in Q), *TAU]
    data = table(header)
    rec, _ = read_recording(write(tmp_path, header, data))
    np.testing.assert_allclose(rec.q, np.radians(data[:, 1:7]), rtol=1e-11)


@pytest.mark.parametrize(
    ("drop", "named"),
    [("tau3", "tau3"), ("t", "t"), ("q2", "q1 … q6"), ("yaw", "yaw"), ("roll_des", "roll_des")],
)
def test_a_missing_column_is_named(tmp_path, drop, named):
    header = [c for c in ["t", *Q, *TAU, *POSE, *(f"{c}_des" for c in POSE)] if c != drop]
    with pytest.raises(InputError, match=f"missing column {named}"):
        read_recording(write(tmp_path, header, table(header)))


def test_a_bad_cell_and_an_uneven_time_step_are_named(tmp_path):
    header = ["t", *Q, *TAU]
    path = write(tmp_path, header, table(header))
    lines = path.read_text().splitlines()
    lines[3] = lines[3].replace(lines[3].split(",")[5], "nan", 1)
    path.write_text("\n".join(lines))
    with pytest.raises(InputError, match=r"line 4, column q5: 'nan' is not a finite number"):
        read_recording(path)
    data = table(header)
    data[3, 0] += 0.5 * DT
    with pytest.raises(InputError, match=r"line 5, column t: .* times must step evenly"):
        read_recording(write(tmp_path, header, data, "uneven.csv"))
