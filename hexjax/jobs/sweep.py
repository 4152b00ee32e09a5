"""What every sweep shares: axes of values from the command line, chunks saved and resumed, CSV.

A sweep (`hexjax sweep gains`, `hexjax sweep plan`) is a list of items — grid cells, planning
problems — computed chunk by chunk, each chunk one batched, sharded program. `run_chunks`
saves every finished chunk as ``chunks/NNNNN.npz`` in the run directory (atomically, with the
fingerprint of the sweep and of the chunk's place in it: `hexjax.files.saved`) and hands the rows
finished so far, in input order, to a callback (which rewrites the sweep's CSV, so rows appear
as chunks finish); a resumed sweep loads the saved chunks instead of computing them, so it
ends with the rows of an uninterrupted one. A chunk that is damaged or another sweep's is
computed again, and said so, never used. ``sweep.json`` holds the sweep's definition, which a
resume reads back.
"""

import csv
import itertools
import json
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from hexjax.errors import InputError, clipped, quoted
from hexjax.files import saved
from hexjax.files.json_file import write_json
from hexjax.runtime.limits import check_count

__all__ = [
    "DEFINITION",
    "Axis",
    "check_grid",
    "grid_values",
    "parse_axis",
    "read_definition",
    "run_chunks",
    "write_csv",
]

DEFINITION = "sweep.json"
CHUNKS = saved.CHUNKS
MAX_CELLS = 1_000_000  # items of one sweep (grid cells, problems), checked before any is made
SPLIT = "split the sweep into several runs, each over part of an axis's LO:HI, or give fewer N"


class Axis(NamedTuple):
    """One swept quantity: its name as typed and its values, in the unit the name carries."""

    name: str
    values: tuple[float, ...]
    log: bool = False


def parse_axis(text: str, option: str) -> Axis:
    """``NAME=LO:HI:N[:log]``: N values from LO to HI, evenly spaced (or geometrically).

    Args:
      text: the argument as typed.
      option: the option it came with (``--param``), for the message.

    Raises:
      InputError: naming the option, the argument and what is expected (N at most
        `MAX_CELLS`).
    """
    expected = f"{option} {quoted(text)}: expected NAME=LO:HI:N or NAME=LO:HI:N:log"
    name, sep, spec = text.partition("=")
    parts = spec.split(":")
    if not sep or not name.strip() or len(parts) not in (3, 4):
        raise InputError(expected)
    if len(parts) == 4 and parts[3] != "log":
        raise InputError(f"{expected} (the fourth field, {quoted(parts[3])}, can only be 'log')")
    try:
        lo, hi, count = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise InputError(f"{expected} (LO, HI numbers, N a whole number)") from None
    if not (math.isfinite(lo) and math.isfinite(hi)) or count < 1:
        raise InputError(f"{expected} (LO, HI finite, N >= 1)")
    if count == 1 and lo != hi:
        raise InputError(f"{option} {quoted(text)}: N = 1 needs LO = HI")
    check_count(count, MAX_CELLS, f"{option} {quoted(text)}: N", SPLIT)
    log = len(parts) == 4
    if log and not (lo > 0 and hi > 0):
        raise InputError(f"{option} {quoted(text)}: a log axis needs LO > 0 and HI > 0")
    values = np.geomspace(lo, hi, count) if log else np.linspace(lo, hi, count)
    return Axis(name.strip(), tuple(float(v) for v in values), log)


def check_grid(axes: Sequence[Axis]) -> None:
    """Refuse a grid of more than `MAX_CELLS` cells, before any is made.

    Raises:
      InputError: naming each axis's size and the cells in all.
    """
    sizes = [len(axis.values) for axis in axes]
    names = " × ".join(f"{axis.name} {n:,}" for axis, n in zip(axes, sizes, strict=True))
    check_count(math.prod(sizes), MAX_CELLS, f"a grid of {names} values: cells", SPLIT)


def grid_values(axes: Sequence[Axis]) -> np.ndarray:
    """(n_cells, n_axes) every combination of the axes' values, the first axis slowest.

    Raises:
      InputError: see `check_grid`.
    """
    check_grid(axes)
    return np.array(list(itertools.product(*(axis.values for axis in axes))), float).reshape(
        -1, len(axes)
    )


def write_definition(out: Path, definition: dict) -> None:
    write_json(out / DEFINITION, definition)


def read_definition(
    out: Path,
    fields: Mapping[str, Callable[[Any], bool]],
    agree: Callable[[dict], bool] = lambda definition: True,
) -> dict:
    """The definition a sweep in ``out`` recorded, each of ``fields`` in it and passing its
    check (``fields[name](value)``; `whole`, `whole_list`, `texts`, `number_rows` check
    the usual kinds), and the fields agreeing with each other (``agree(definition)``).

    Raises:
      InputError: there is none (not a sweep's run directory), or it is damaged: not JSON, not
        an object, or a field missing or malformed (named); the remedy, ``--force``, named.
    """
    path = Path(out) / DEFINITION
    if not path.is_file():
        raise InputError(f"--resume {out}: no sweep to continue there (no {DEFINITION})")
    try:
        definition = json.loads(path.read_text())
    except (OSError, ValueError) as err:  # UnicodeDecodeError is a ValueError
        definition, why = None, f"not JSON ({clipped(str(err))})"
    else:
        why = "not a JSON object"
    if isinstance(definition, dict):
        bad = [name for name, check in fields.items() if not _passes(check, definition, name)]
        why = f"{', '.join(bad)} missing or malformed" if bad else ""
        if not why and not agree(definition):
            why = f"its {', '.join(fields)} do not agree"
    if why:
        raise InputError(
            f"{path} is damaged ({why}): the sweep in {out} cannot be continued; pass --force "
            "(without --resume) to start it over"
        )
    return definition


def _passes(check: Callable[[Any], bool], definition: dict, name: str) -> bool:
    try:
        return name in definition and bool(check(definition[name]))
    except (TypeError, ValueError):
        return False


def whole(value: Any, least: int = 0) -> bool:
    """Whether a JSON value is a whole number (not a boolean) of at least ``least``."""
    return isinstance(value, int) and not isinstance(value, bool) and value >= least


def whole_list(value: Any) -> bool:
    """Whether a JSON value is a non-empty list of whole numbers >= 0."""
    return isinstance(value, list) and bool(value) and all(map(whole, value))


def texts(value: Any) -> bool:
    """Whether a JSON value is a list of strings."""
    return isinstance(value, list) and all(isinstance(v, str) for v in value)


def number_rows(value: Any) -> bool:
    """Whether a JSON value is a non-empty list of rows of finite numbers, all one length."""
    if not isinstance(value, list) or not value:
        return False
    numbers = (isinstance(v, (int, float)) and math.isfinite(v) for row in value for v in row)
    return len({len(row) for row in value if isinstance(row, list)}) == 1 and all(numbers)


def _chunk_path(out: Path, index: int) -> Path:
    return Path(out) / CHUNKS / f"{index:05d}.npz"


def run_chunks(
    out: Path,
    n_items: int,
    chunk_size: int,
    compute: Callable[[np.ndarray], dict[str, np.ndarray]],
    fingerprint: dict,
    *,
    on_rows: Callable[[dict[str, np.ndarray]], None] | None = None,
    progress: Callable[[int, int], None] | None = None,
    notice: Callable[[str], None] | None = None,
) -> dict[str, np.ndarray]:
    """Computes ``n_items`` items in chunks of ``chunk_size``, saving and resuming each.

    Args:
      out: the run directory; chunks go to ``out/chunks/``.
      n_items: items in all.
      chunk_size: items per chunk (the last one may hold fewer).
      compute: ``compute(indices (c,)) -> {name: (c, …) array}`` for the items of a chunk.
      fingerprint: what produces the items (`hexjax.files.saved.fingerprint`: the sweep's command,
        config and definition); a saved chunk is used only if it has the same, and the same
        place in the same layout.
      on_rows: called after each chunk with every finished item's arrays, in item order.
      progress: called as ``progress(chunks_done, n_chunks)``, first with 0.
      notice: called with a message for each saved chunk that is not used (damaged or
        another sweep's) and is computed again.

    Returns:
      ``{name: (n_items, …)}``, the chunks concatenated.
    """
    (Path(out) / CHUNKS).mkdir(parents=True, exist_ok=True)
    n_chunks = -(-n_items // chunk_size)
    finished: list[dict[str, np.ndarray]] = []
    if progress is not None:
        progress(0, n_chunks)
    for index in range(n_chunks):
        path = _chunk_path(out, index)
        indices = np.arange(index * chunk_size, min((index + 1) * chunk_size, n_items))
        mark = fingerprint | {"chunk": index, "items": [int(indices[0]), len(indices), n_items]}
        rows = None
        if path.exists():
            try:
                rows = saved.load(path, mark)
            except saved.SavedFileError as err:
                if notice is not None:
                    notice(f"{err}; computing chunk {index} again")
        if rows is None:
            rows = {name: np.asarray(value) for name, value in compute(indices).items()}
            saved.save(path, rows, mark)
        finished.append(rows)
        joined = {name: np.concatenate([r[name] for r in finished]) for name in rows}
        if on_rows is not None:
            on_rows(joined)
        if progress is not None:
            progress(index + 1, n_chunks)
    return joined


def write_csv(path: Path, columns: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
    """A CSV with a header; floats written in full (shortest round-trip) precision."""

    def cell(value):
        if isinstance(value, (bool, np.bool_)):
            return str(bool(value)).lower()
        if isinstance(value, (float, np.floating)):
            return repr(float(value))
        if isinstance(value, np.integer):
            return int(value)
        return value

    partial = path.with_suffix(".partial")
    with partial.open("w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(columns)
        writer.writerows([[cell(v) for v in row] for row in rows])
    partial.replace(path)
