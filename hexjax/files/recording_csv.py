"""Recordings of a hexapod's run, for `hexjax identify`, read from CSV.

Columns (a header names them; others are ignored):

- `t`: time, s, at a fixed step (the control step the torques were held over);
- the measured crank angles: `q_enc1 … q_enc6` (rad) where the file has them — a
  `hexjax simulate` run's `trajectory.csv`, whose `q1 … q6` are the plant's true angles — else
  `q1 … q6` (rad) or `q1_deg … q6_deg`;
- `tau1 … tau6`: the torque commanded to each servo over the step, N·m;
- optionally a measured plate pose, all of `x, y, z, roll, pitch, yaw` (m, rad);
- optionally the pose the controller was told to follow, all of `x_des … yaw_des` (m, rad),
  as a `hexjax simulate` run writes it (the fit's instruments, `hexjax.identification.fit`).

Read by the one CSV reader (`hexjax.files.csv_reader`); every cell must be a finite number
(file, line and column named), the times must step evenly, and the rows are bounded
(`MAX_ROWS`) before anything is converted.
"""

from pathlib import Path

import numpy as np

from hexjax.control.reference import POSE_COLUMNS
from hexjax.errors import InputError, clipped
from hexjax.files.csv_reader import finite_number, read_table
from hexjax.identification.shooting import Recording
from hexjax.runtime.limits import check_count

__all__ = ["MAX_ROWS", "read_recording"]

MAX_ROWS = 1_000_000  # rows of one recording: 1000 s at 1 kHz
MIN_ROWS = 3
STEP_TOLERANCE = 1e-6  # of the mean step, how far a time step may stray from it
JOINTS = range(1, 7)
# Each way of naming the measured angles: its column names and the factor to rad; first found.
ANGLE_COLUMNS = (
    ([f"q_enc{i}" for i in JOINTS], 1.0),
    ([f"q{i}" for i in JOINTS], 1.0),
    ([f"q{i}_deg" for i in JOINTS], np.pi / 180),
)
TORQUE_COLUMNS = [f"tau{i}" for i in JOINTS]
REFERENCE_COLUMNS = [f"{c}_des" for c in POSE_COLUMNS]


def read_recording(path: str | Path) -> tuple[Recording, float]:
    """A recording and its time step, s (numpy arrays, SI).

    Raises:
      InputError: the file is unreadable, a column is missing (named) or holds a cell that is
        not a finite number (file, line, column named), the pose or the reference is partly
        recorded, there are fewer than three rows or more than `MAX_ROWS`, or the times do not
        step evenly.
    """
    header, rows = read_table(path, "recording")
    check_count(len(rows), MAX_ROWS, f"recording {path}: rows", "split the recording")
    present = set(header)
    angles, factor = next(
        ((names, f) for names, f in ANGLE_COLUMNS if present >= set(names)), (None, 1.0)
    )
    missing = [c for c in ["t", *TORQUE_COLUMNS] if c not in present]
    if angles is None or missing:
        need = missing + ([] if angles else ["q1 … q6 (or q_enc1 … q_enc6, or q1_deg … q6_deg)"])
        raise InputError(
            f"recording {path}: missing column {', '.join(need)}; a recording needs t (s), the "
            f"measured angles q1 … q6 (rad) and the torques tau1 … tau6 (N·m); the header has "
            f"{clipped(', '.join(header)) or 'nothing'}"
        )
    pose = _all_or_none(path, present, list(POSE_COLUMNS), "a pose")
    reference = _all_or_none(path, present, REFERENCE_COLUMNS, "a reference pose")
    if len(rows) < MIN_ROWS:
        raise InputError(f"recording {path}: {len(rows)} data row(s); it needs {MIN_ROWS} or more")
    columns = ["t", *angles, *TORQUE_COLUMNS, *pose, *reference]
    table = np.array([[finite_number(str(path), n, c, row[c]) for c in columns] for n, row in rows])
    dt = _time_step(path, table[:, 0], [line for line, _ in rows])
    return Recording(
        q=table[:, 1:7] * factor,
        tau=table[:, 7:13],
        pose=table[:, 13:19] if pose else None,
        reference=table[:, -6:] if reference else None,
    ), dt


def _all_or_none(path, present: set, names: list[str], what: str) -> list[str]:
    """`names` if the header has them all, [] if none.

    Raises:
      InputError: it has some of them only (the missing named).
    """
    found = [c for c in names if c in present]
    if found and len(found) < len(names):
        absent = [c for c in names if c not in present]
        raise InputError(
            f"recording {path}: {what} needs all of {', '.join(names)} (m, rad); "
            f"missing column {', '.join(absent)}"
        )
    return found


def _time_step(path, t: np.ndarray, lines: list[int]) -> float:
    """The recording's time step, its times checked to step evenly and forward."""
    steps = np.diff(t)
    dt = float(np.mean(steps))
    bad = np.flatnonzero(~(np.abs(steps - dt) <= STEP_TOLERANCE * abs(dt)) | ~(steps > 0))
    if bad.size:
        i = int(bad[0]) + 1
        raise InputError(
            f"recording {path}, line {lines[i]}, column t: t = {t[i]:g} s steps "
            f"{steps[i - 1]:g} s from the row before, the recording's mean step {dt:g} s; "
            "times must step evenly (the torques are held over a fixed control step)"
        )
    return dt
