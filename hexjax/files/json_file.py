"""JSON files of runs (``summary.json``, ``manifest.json``, a checkpoint's fingerprint): numpy
and JAX values as plain JSON numbers and lists."""

import json
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["to_jsonable", "write_json"]


def to_jsonable(value: Any) -> Any:
    """numpy/JAX scalars and arrays → Python numbers and lists, recursively."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if hasattr(value, "shape") and hasattr(value, "dtype"):
        array = np.asarray(value)
        return array.item() if array.ndim == 0 else array.tolist()
    return value


def write_json(path: str | Path, value: Any) -> Path:
    """Write value (numpy allowed inside) as indented JSON; returns the path."""
    path = Path(path)
    path.write_text(json.dumps(to_jsonable(value), indent=2, allow_nan=True) + "\n")
    return path
