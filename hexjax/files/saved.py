"""A run's saved progress: checkpoints and chunks that know what produced them, read defensively.

A resumable run saves its progress as ``.npz`` files — `hexjax plan`'s and `hexjax tune`'s
``checkpoint.npz``, a sweep's ``chunks/NNNNN.npz`` — through `save`, which writes atomically
beside the arrays a record of them (``__saved__``: the name, dtype and shape of each, and the
run's `fingerprint`: the command, the resolved config, sizes, seed and hexjax's version).
`load` gives back exactly the arrays saved or raises `SavedFileError`: a file truncated,
empty, damaged (the zip's CRC-32 catches a flipped byte), missing an array, or written by
another run (`ForeignFileError`, naming what differs) is never used.
"""

import json
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from hexjax._version import __version__
from hexjax.errors import InputError
from hexjax.files.json_file import to_jsonable

__all__ = [
    "CHECKPOINT",
    "CHUNKS",
    "ForeignFileError",
    "SavedFileError",
    "clear_progress",
    "fingerprint",
    "load",
    "progress_in",
    "save",
]

CHECKPOINT = "checkpoint.npz"  # `hexjax plan`'s and `hexjax tune`'s
CHUNKS = "chunks"  # a sweep's folder of chunks
_RECORD = "__saved__"  # the array holding the record of the others and the fingerprint
_SHOWN_DIFFERENCES = 4  # differences a message names; the rest counted
_SHOWN_CHARS = 60  # characters of a value a message quotes


class SavedFileError(InputError):
    """A saved file that cannot be used: unreadable, damaged, incomplete or another run's."""


class ForeignFileError(SavedFileError):
    """A saved file written by another run (other command, config, sizes, seed or version)."""


def fingerprint(command: str, config=None, **parts: Any) -> dict:
    """What produced a saved file, as JSON values (so that it compares equal once read back).

    Args:
      command: the verb, e.g. "plan", "sweep gains".
      config: the run's resolved `hexjax.config.Config` (SI values), or None.
      parts: the other inputs that change the results: sizes, seed, a sweep's definition…

    Returns:
      ``{"command", "hexjax_version", "config", **parts}``.
    """
    record = {"command": command, "hexjax_version": __version__, **parts}
    if config is not None:
        record["config"] = config.model_dump()
    return json.loads(json.dumps(to_jsonable(record)))


def save(path: Path, arrays: Mapping[str, Any], fingerprint: dict) -> None:
    """Write ``arrays`` ({name: array}) and ``fingerprint`` to the ``.npz`` ``path``, atomically:
    an interrupted save leaves the file before it (or none) in place."""
    arrays = {name: np.asarray(value) for name, value in arrays.items()}
    contents = {name: [a.dtype.str, list(a.shape)] for name, a in arrays.items()}
    record = json.dumps({"fingerprint": fingerprint, "arrays": contents})
    partial = Path(path).with_suffix(".partial.npz")
    np.savez(partial, **{_RECORD: np.array(record)}, **arrays)
    partial.replace(path)


def load(path: Path, fingerprint: dict) -> dict[str, np.ndarray]:
    """The arrays `save` wrote to ``path``, checked against the reader's ``fingerprint``.

    Raises:
      ForeignFileError: the file was saved by another run; the message names what differs.
      SavedFileError: the file is unreadable, truncated, damaged, or lacks an array it records.
    """
    try:
        with np.load(path, allow_pickle=False) as file:
            if not hasattr(file, "files") or _RECORD not in file.files:
                raise SavedFileError(f"{path}: not a file hexjax saved (no record of its arrays)")
            record = json.loads(str(file[_RECORD]))
            if missing := sorted(set(record["arrays"]) - set(file.files)):
                raise SavedFileError(f"{path}: incomplete, without {', '.join(missing)}")
            differences = _differences(record["fingerprint"], fingerprint)
            if differences:
                raise ForeignFileError(f"{path} was saved by another run: {differences}")
            arrays = {name: file[name] for name in record["arrays"]}
            saved_as = {name: [a.dtype.str, list(a.shape)] for name, a in arrays.items()}
    except SavedFileError:
        raise
    except Exception as err:  # zipfile, zlib, numpy's header parser, json: each fails its way
        why = f"{type(err).__name__}: {err}"
        raise SavedFileError(f"{path}: damaged or incomplete ({why})") from None
    if saved_as != record["arrays"]:
        raise SavedFileError(f"{path}: damaged (its arrays are not those it records)")
    return arrays


def _differences(saved: Any, wanted: dict) -> str:
    """What differs between two fingerprints, as ``key: X there, Y here`` (dotted keys), or ""."""
    there, here = _flat(saved), _flat(wanted)
    keys = [k for k in {**here, **there} if there.get(k, "absent") != here.get(k, "absent")]
    shown = [
        f"{k}: {_short(there.get(k, 'absent'))} there, {_short(here.get(k, 'absent'))} here"
        for k in keys[:_SHOWN_DIFFERENCES]
    ]
    if len(keys) > _SHOWN_DIFFERENCES:
        shown.append(f"and {len(keys) - _SHOWN_DIFFERENCES} more")
    return "; ".join(shown)


def _flat(value: Any, prefix: str = "") -> dict[str, Any]:
    """A nested dict as {"a.b.c": leaf}; anything else as {prefix: value}."""
    if not isinstance(value, dict):
        return {prefix or "fingerprint": value}
    flat: dict[str, Any] = {}
    for key, item in value.items():
        flat |= _flat(item, f"{prefix}.{key}" if prefix else str(key))
    return flat


def _short(value: Any) -> str:
    text = json.dumps(value) if not isinstance(value, str) else value
    return text if len(text) <= _SHOWN_CHARS else text[: _SHOWN_CHARS - 1] + "…"


def progress_in(folder: Path) -> list[str]:
    """The saved progress in a run folder: "checkpoint.npz", "N chunks" (empty list if none)."""
    folder, found = Path(folder), []
    if (folder / CHECKPOINT).is_file():
        found.append(CHECKPOINT)
    chunks = sorted((folder / CHUNKS).glob("*.npz")) if (folder / CHUNKS).is_dir() else []
    if chunks:
        found.append(f"{len(chunks)} saved chunk{'s' * (len(chunks) > 1)} in {CHUNKS}/")
    return found


def clear_progress(folder: Path) -> None:
    """Remove a run folder's saved progress (its checkpoint, partial ones, its chunks)."""
    folder = Path(folder)
    for name in (CHECKPOINT, Path(CHECKPOINT).with_suffix(".partial.npz").name):
        (folder / name).unlink(missing_ok=True)
    if (folder / CHUNKS).is_dir():
        shutil.rmtree(folder / CHUNKS)
