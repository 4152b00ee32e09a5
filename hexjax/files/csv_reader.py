"""CSV files read defensively: one reader for `--targets`, `--reference` and a run's
`trajectory.csv`.

`read_table` reads a header and its rows as UTF-8 (a byte-order mark, which spreadsheets
write, is dropped) and refuses, with an `InputError` naming the file and the line, a row with
more cells than the header (a cell that would be dropped silently) or fewer (a file cut
mid-row), a header that names a column twice, and a file that is not UTF-8 text.
"""

import csv
import math
from pathlib import Path

from hexjax.errors import InputError, clipped, quoted

__all__ = ["Row", "finite_number", "read_table"]

Row = tuple[int, dict[str, str]]  # a data row: its line number (1-based), column -> cell


def read_table(path: str | Path, what: str) -> tuple[list[str], list[Row]]:
    """The header of a CSV file (its names stripped) and its data rows; blank lines skipped.

    Args:
      path: the file.
      what: what it holds, for the messages (``--targets``, ``pose reference``).

    Raises:
      InputError: the file is unreadable or not UTF-8 text, has no header, names a column
        twice, or has a row whose cell count is not the header's (file and line named).
    """
    try:
        with Path(path).open(newline="", encoding="utf-8-sig") as file:
            reader = csv.reader(file)
            header = [name.strip() for name in next(reader, [])]
            twice = sorted({name for name in header if header.count(name) > 1})
            if twice:
                raise InputError(
                    f"{what} {path}: the header names column(s) {clipped(', '.join(twice))} "
                    "twice; name each column once"
                )
            rows = [_row(path, what, header, reader.line_num, c) for c in reader if c]
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise InputError(f"cannot read {what} {path}: {clipped(str(err))}") from None
    if not header:
        raise InputError(f"{what} {path}: empty, no header (a line of column names)")
    return header, rows


def _row(path, what: str, header: list[str], line: int, cells: list[str]) -> Row:
    """One data row as a `Row`, its cell count checked against the header's."""
    if len(cells) != len(header):
        why = (
            "more cells than the header has columns: nothing may be dropped"
            if len(cells) > len(header)
            else "fewer cells than the header has columns: a row cut short (a truncated file?)"
        )
        raise InputError(
            f"{what} {path}, line {line}: {len(cells)} cells, the header {len(header)}; {why}"
        )
    return line, dict(zip(header, cells, strict=True))


def finite_number(where: str, line: int, column: str, text: str) -> float:
    """The finite number written in one cell, `text`.

    Raises:
      InputError: it is not one (``WHERE, line N, column C: 'x' is not a finite number``).
    """
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise InputError(
            f"{where}, line {line}, column {column}: {quoted(text)} is not a finite number"
        )
    return value
