"""Run directories: every CLI command writes its outputs under one folder.

`runs/<verb>-<timestamp>/` (or `--out DIR`) holds the resolved `config.yaml`, a
`manifest.json` (command line, versions, git commit, device, seed, start time, wall
seconds, status), the command's `summary.json`, and its CSVs and plots. The manifest is
written when the run starts and again when it ends, however it ends, so an interrupted run
still says what it was.
"""

import contextlib
import datetime as dt
import json
import platform
import subprocess
import sys
import time
from collections.abc import Iterator
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np


def default_run_dir(verb: str, root: str | Path = "runs") -> Path:
    """`root/<verb>-<YYYYmmdd-HHMMSS>`, made unique with a suffix if it exists."""
    stamp = dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    path = Path(root) / f"{verb}-{stamp}"
    suffix = 1
    while path.exists():
        path = Path(root) / f"{verb}-{stamp}-{suffix}"
        suffix += 1
    return path


def _git_commit() -> str | None:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=5,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode != 0:
        return None
    return out.stdout.strip() or None


def _version(package: str) -> str | None:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return None


def _device() -> str:
    import jax

    device = jax.devices()[0]
    return f"{device.platform}:{getattr(device, 'device_kind', '')}".rstrip(":")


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


@contextlib.contextmanager
def run_directory(
    verb: str, out: str | Path | None, config, *, seed: int | None = None, argv=None
) -> Iterator[Path]:
    """Create the run directory, write config and manifest, yield the path.

    On exit the manifest gains `wall_s` and `status` ("ok", "interrupted" or "failed: …").

    Args:
      verb: the CLI verb, for the default folder name.
      out: the folder, or None for `default_run_dir(verb)`.
      config: a `hexjax.config.Config` (dumped as `config.yaml`), or None.
      seed: the run's PRNG seed, if any.
      argv: the command line; `sys.argv` if None.
    """
    path = Path(out) if out is not None else default_run_dir(verb)
    path.mkdir(parents=True, exist_ok=True)
    if config is not None:
        config.dump(path / "config.yaml")
    start = time.time()
    manifest = {
        "command": list(sys.argv if argv is None else argv),
        "verb": verb,
        "hexjax_version": _version("hexjax"),
        "git_commit": _git_commit(),
        "python": platform.python_version(),
        "jax_version": _version("jax"),
        "mujoco_version": _version("mujoco"),
        "device": _device(),
        "seed": seed,
        "start_time": dt.datetime.fromtimestamp(start, dt.timezone.utc).isoformat(),
        "wall_s": None,
        "status": "running",
    }
    write_json(path / "manifest.json", manifest)
    status = "failed"
    try:
        yield path
        status = "ok"
    except KeyboardInterrupt:
        status = "interrupted"
        raise
    except BaseException as err:
        status = f"failed: {type(err).__name__}: {err}"
        raise
    finally:
        manifest.update(wall_s=time.time() - start, status=status)
        write_json(path / "manifest.json", manifest)
