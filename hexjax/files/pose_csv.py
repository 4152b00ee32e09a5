"""Pose paths read from CSV files: a reference for `hexjax simulate`, a run's desired pose.

The table is read by the one CSV reader (`hexjax.files.csv_reader`); its cells are checked
here (finite numbers, strictly increasing times) and named by file, line and column in every
error. The result feeds `hexjax.control.reference.interpolate_poses`.
"""

from pathlib import Path

import numpy as np

from hexjax.control.reference import POSE_COLUMNS, first_non_increasing
from hexjax.errors import InputError, clipped
from hexjax.files.csv_reader import Row, finite_number, read_table

__all__ = ["pose_table", "read_pose_csv"]


def read_pose_csv(path: str | Path, suffix: str = "") -> tuple[np.ndarray, np.ndarray]:
    """Read a pose path from CSV with a header naming at least `t, x, y, z, roll, pitch, yaw`.

    Values in SI (s, m, rad); other columns (a planner's `q1…`) are ignored. Every value must be
    a finite number, the times must increase strictly, and there must be two rows or more.
    With a `suffix`, the pose columns are `x<suffix>, …` (`_des`: a tracking run's desired pose).

    Returns:
      times (M,) s and poses (M, 6) SI.

    Raises:
      InputError: an unreadable file (`hexjax.files.csv_reader.read_table`), a missing column, too
        few rows, a value that is not a finite number or a time that does not increase; naming the
        file, line and column.
    """
    return pose_table(path, *read_table(path, "pose reference"), suffix)


def pose_table(
    path: str | Path, header: list[str], rows: list[Row], suffix: str = ""
) -> tuple[np.ndarray, np.ndarray]:
    """`read_pose_csv` of a table already read (`read_table`'s header and rows of `path`)."""
    wanted = ("t", *(column + suffix for column in POSE_COLUMNS))
    missing = [c for c in wanted if c not in header]
    if missing:
        raise InputError(
            f"{path}: missing column {', '.join(missing)}; a pose reference needs the columns "
            f"{', '.join(wanted)} (s, m, rad); the header has "
            f"{clipped(', '.join(header)) or 'nothing'}"
        )
    if len(rows) < 2:
        raise InputError(f"{path}: {len(rows)} data row(s); a pose reference needs two or more")
    table = np.array(
        [[finite_number(str(path), line, c, row[c]) for c in wanted] for line, row in rows]
    )
    back = first_non_increasing(table[:, 0])
    if back is not None:
        raise InputError(
            f"{path}, line {rows[back][0]}, column t: t = {table[back, 0]:g} s does not follow "
            f"t = {table[back - 1, 0]:g} s of the row before; times must increase strictly"
        )
    return table[:, 0], table[:, 1:]
