"""CSV files read defensively: one reader for `--targets`, `--reference` and a run's
`trajectory.csv`.

`read_table` reads a header and its rows as UTF-8 (a byte-order mark, which spreadsheets
write, is dropped) and refuses, with an `InputError` naming the file and the line, a row with
more cells than the header (a cell that would be dropped silently) or fewer (a file cut
mid-row), a header that names a column twice or is one cell of names split by another
separator (`;`, a tab), a file that is not UTF-8 text, and one larger than `MAX_BYTES` or
`MAX_ROWS` (before it is read, or as soon as the row count passes it).
"""

import csv
import math
import os
from pathlib import Path

from hexjax.errors import InputError, clipped, quoted
from hexjax.runtime.limits import check_count

__all__ = ["MAX_BYTES", "MAX_ROWS", "Row", "finite_number", "read_table"]

Row = tuple[int, dict[str, str]]  # a data row: its line number (1-based), column -> cell
# The largest CSV input: 10⁶ rows (a 1 kHz recording of 16 min; a row takes ~1 kB once read),
# 256 MB. A longer path or recording is split into several runs.
MAX_ROWS, MAX_BYTES = 1_000_000, 256 * 2**20
_SPLIT = "split it into several files (and runs)"
_OTHER_SEPARATORS = (";", "\t", "|")


def read_table(path: str | Path, what: str) -> tuple[list[str], list[Row]]:
    """The header of a CSV file (its names stripped) and its data rows; blank lines skipped.

    Args:
      path: the file.
      what: what it holds, for the messages (``--targets``, ``pose reference``).

    Raises:
      InputError: the file is unreadable or not UTF-8 text, has no header, names a column
        twice, separates its names by another character than a comma, has a row whose cell
        count is not the header's (file and line named), or is larger than `MAX_BYTES` or
        `MAX_ROWS`.
    """
    try:
        size = os.stat(path).st_size
        check_count(size, MAX_BYTES, f"{what} {path}: bytes", _SPLIT)
        with Path(path).open(newline="", encoding="utf-8-sig") as file:
            reader = csv.reader(file)
            header = [name.strip() for name in next(reader, [])]
            _check_header(path, what, header)
            rows = []
            for cells in filter(None, reader):
                rows.append(_row(path, what, header, reader.line_num, cells))
                check_count(len(rows), MAX_ROWS, f"{what} {path}: rows", _SPLIT)
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise InputError(f"cannot read {what} {path}: {clipped(str(err))}") from None
    if not header:
        raise InputError(f"{what} {path}: empty, no header (a line of column names)")
    return header, rows


def _check_header(path, what: str, header: list[str]) -> None:
    """Refuse a header that names a column twice, or whose one cell holds names that another
    separator splits (a spreadsheet's `;`: every row would be one cell)."""
    twice = sorted({name for name in header if header.count(name) > 1})
    if twice:
        raise InputError(
            f"{what} {path}: the header names column(s) {clipped(', '.join(twice))} "
            "twice; name each column once"
        )
    separator = next((s for s in _OTHER_SEPARATORS if len(header) == 1 and s in header[0]), None)
    if separator is not None:
        raise InputError(
            f"{what} {path}: the header {quoted(header[0])} is one cell of names separated by "
            f"{separator!r}; a CSV file separates its cells by commas"
        )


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
