"""Run directories: every CLI command writes its outputs under one folder.

`runs/<verb>-<timestamp>/` (or `--out DIR`) holds the resolved `config.yaml`, a
`manifest.json` (command line, versions, git commit, device, seed, start time, wall
seconds, status), the command's `summary.json`, and its CSVs and plots. The manifest is
written when the run starts and again when it ends, however it ends, so an interrupted run
still says what it was: `status` is "ok", "interrupted" (Ctrl-C, or SIGTERM from `timeout` or
a batch scheduler; `signal` names which) or "failed: …". A folder that holds a finished run,
or the saved progress of an unfinished one (`hexjax.files.saved`: a checkpoint, chunks), is not
written over unless asked (`force`, which clears that progress); an unfinished one can be
continued (`resume`), with the command that `resume_command` gives. While a run writes its
folder it holds the folder's lock (`lock_folder`): a second writer is refused, naming the
holder's pid.
"""

import contextlib
import datetime as dt
import fcntl
import json
import os
import platform
import shlex
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from importlib import metadata
from pathlib import Path
from typing import Any

from hexjax._version import __version__
from hexjax.errors import InputError
from hexjax.files import saved
from hexjax.files.json_file import write_json

MANIFEST = "manifest.json"
LOCK = ".hexjax.lock"  # held by the process writing the folder, its pid inside
# Options of a recorded command that a resume replaces, each with whether it takes a value.
_RUN_OPTIONS = {"--out": True, "--resume": True, "--force": False}


class Terminated(BaseException):
    """The process got SIGTERM while in a run directory: it ends the run as Ctrl-C does.

    A `BaseException`, so that `except Exception` lets it through, as it does Ctrl-C.
    """

    exit_status = 128 + signal.SIGTERM  # 143, the shell's status of a process ended by SIGTERM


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
    """HEAD of hexjax's own source tree: the git repository whose top folder holds the
    imported `hexjax` package (an installed copy inside another repository, a virtual
    environment's site-packages say, has none). Where there is none (a copy of the tree on
    another machine), the environment variable ``HEXJAX_GIT_COMMIT``, if set."""
    fallback = os.environ.get("HEXJAX_GIT_COMMIT") or None
    package = Path(__file__).resolve().parents[1]  # the hexjax package, not its files/
    try:
        out = subprocess.run(
            ["git", "rev-parse", "--show-toplevel", "HEAD"],
            cwd=package,
            capture_output=True,
            text=True,
            timeout=5,
        )
    except (OSError, subprocess.SubprocessError):
        return fallback
    lines = out.stdout.split()
    if out.returncode != 0 or len(lines) != 2 or Path(lines[0]).resolve() != package.parent:
        return fallback
    return lines[1]


def _version(package: str) -> str | None:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return None


def _device() -> str:
    from hexjax.runtime import platforms

    device = platforms.start()[0]
    return f"{device.platform}:{getattr(device, 'device_kind', '')}".rstrip(":")


def environment() -> dict[str, Any]:
    """Where this process runs: hexjax's version and git commit, Python, jax, jaxlib and
    mujoco versions, and JAX's default device (e.g. "gpu:NVIDIA H100 80GB HBM3")."""
    return {
        "hexjax_version": __version__,
        "git_commit": _git_commit(),
        "python": platform.python_version(),
        "jax_version": _version("jax"),
        "jaxlib_version": _version("jaxlib"),
        "mujoco_version": _version("mujoco"),
        "device": _device(),
    }


# The manifest's fields that are read back, and the types a readable manifest gives them.
_MANIFEST_TYPES = {"command": list, "verb": str, "seed": (int, type(None)), "status": str}


def read_manifest(path: str | Path) -> dict[str, Any] | None:
    """The manifest of the run in folder `path`, or None if it holds none (or none readable:
    not JSON, not an object, or a field that is read back of the wrong type)."""
    try:
        manifest = json.loads((Path(path) / MANIFEST).read_text())
    except (OSError, ValueError):  # UnicodeDecodeError is a ValueError
        return None
    if not isinstance(manifest, dict):
        return None
    for key, kind in _MANIFEST_TYPES.items():
        if key in manifest and not isinstance(manifest[key], kind):
            return None
    if not all(isinstance(word, str) for word in manifest.get("command", [])):
        return None
    return manifest


def _check_manifest_readable(path: str | Path, manifest: dict | None, force: bool) -> None:
    """Refuse a folder whose manifest is there but damaged, unless `force`: its run cannot be
    continued (its command, verb and seed are lost), only started over.

    Raises:
      InputError: naming the manifest and the one remedy, ``--force``.
    """
    file = Path(path) / MANIFEST
    if manifest is None and not force and file.is_file():
        raise InputError(
            f"{file} is damaged (not a readable manifest): the run in {path} cannot be "
            "continued; pass --force to discard it and start over, or give another --out"
        )


def manifest_of_run(path: str | Path, verb: str) -> dict[str, Any]:
    """The manifest of the `verb` run that ``--resume PATH`` continues.

    Raises:
      InputError: the manifest is damaged (`_check_manifest_readable`), missing, or another
        verb's.
    """
    manifest = read_manifest(path)
    _check_manifest_readable(path, manifest, force=False)
    if manifest is None or manifest.get("verb") != verb:
        raise InputError(f"--resume {path}: no {verb} run to continue there")
    return manifest


def check_run_directory(path: str | Path, *, force: bool = False, resume: bool = False) -> None:
    """Refuse to write over a finished run, an unfinished run's saved progress, or a folder of
    other files, in `path` unless `force`; `resume` needs a run.

    Raises:
      InputError: `path` holds a finished run (manifest status "ok") and neither `force` nor
        `resume` is given; `path` holds a checkpoint or chunks (`hexjax.files.saved.progress_in`)
        and neither is given; `path` is a folder of files but no run and `force` is not given;
        `resume` and no run in `path`; both `force` and `resume`; `path` is a file; its
        manifest is damaged and `force` is not given.
    """
    if force and resume:
        raise InputError("--force and --resume exclude each other: overwrite a run, or continue it")
    if Path(path).exists() and not Path(path).is_dir():
        raise InputError(f"{path} is a file, not a run folder: give a folder for the run")
    manifest = read_manifest(path)
    _check_manifest_readable(path, manifest, force)
    if resume and manifest is None:
        raise InputError(f"--resume {path}: no run to continue there (no readable {MANIFEST})")
    if manifest is not None and manifest.get("status") == "ok" and not (force or resume):
        raise InputError(
            f"--out {path} holds a finished run ({MANIFEST}: status ok); "
            "pass --force to overwrite it or --resume to continue it"
        )
    progress = saved.progress_in(path) if Path(path).is_dir() else []
    if progress and not (force or resume):
        raise InputError(
            f"--out {path} holds the saved progress of an unfinished run "
            f"({', '.join(progress)}): pass --resume {shlex.quote(str(path))} to continue it, "
            "or --force to discard it and start anew"
        )
    others = [p for p in Path(path).iterdir() if p.name != LOCK] if Path(path).is_dir() else []
    if manifest is None and others and not force:
        raise InputError(
            f"--out {path} is a folder of other files, not a run: give a new or empty folder, "
            "or pass --force to write the run into it"
        )


def resume_command(path: str | Path) -> str | None:
    """The shell command that continues the run in `path`: its recorded command with
    `--resume PATH` in place of `--out`, `--force` and `--resume`; None without a manifest.

    E.g. `hexjax plan --config c.yaml --out runs/p` → `hexjax plan --config c.yaml --resume runs/p`.
    """
    manifest = read_manifest(path)
    if manifest is None or not manifest.get("command"):
        return None
    program, *args = map(str, manifest["command"])
    if Path(program).name == "__main__.py":  # `python -m hexjax` records its __main__.py
        program = "python -m hexjax"
    kept = _without_options(args, _RUN_OPTIONS)
    return " ".join([program, shlex.join([*kept, "--resume", str(path)])])


def _without_options(args: list[str], options: dict[str, bool]) -> list[str]:
    """`args` less each of `options` (`--opt value`, `--opt=value`, or a bare flag)."""
    kept, value_next = [], False
    for arg in args:
        name = arg.split("=", 1)[0]
        if value_next:
            value_next = False
        elif name in options:
            value_next = options[name] and "=" not in arg
        else:
            kept.append(arg)
    return kept


@contextlib.contextmanager
def terminate_on_sigterm() -> Iterator[None]:
    """While inside, SIGTERM raises `Terminated` in the main thread; the previous handler after.

    Outside the main thread (where Python cannot set handlers) it changes nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)


def _raise_terminated(signum: int, frame: Any) -> None:
    raise Terminated(f"ended by {signal.Signals(signum).name}")


@contextlib.contextmanager
def lock_folder(path: str | Path) -> Iterator[None]:
    """Hold the folder `path` (which exists) for this process while inside: a lock file in it
    (`LOCK`, `fcntl.flock`ed, this process's pid inside), removed on the way out.

    The kernel releases the lock of a process that ends, however it ends, so a lock file left
    by a killed one blocks nobody.

    Raises:
      InputError: another process holds the folder (its pid named); the folder cannot be
        written.
    """
    lock = Path(path) / LOCK
    while True:
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as err:
            raise InputError(f"cannot write into the run folder {path}: {err.strerror}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
            os.close(fd)
            raise InputError(
                f"the run folder {path} is being written by another process (pid {holder}): "
                "wait for it to end, or give this run another folder"
            ) from None
        if _is_file(fd, lock):
            break
        os.close(fd)  # a holder that ended removed that file between our open and lock: again
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield
    finally:
        lock.unlink(missing_ok=True)  # while held: the next writer makes a new one
        os.close(fd)


def _is_file(fd: int, path: Path) -> bool:
    """Whether the open file `fd` is the file now at `path`."""
    try:
        return os.path.samestat(os.fstat(fd), os.stat(path))
    except FileNotFoundError:
        return False


@contextlib.contextmanager
def run_directory(
    verb: str,
    out: str | Path | None,
    config,
    *,
    seed: int | None = None,
    argv=None,
    force: bool = False,
    resume: bool = False,
) -> Iterator[Path]:
    """Create the run directory, lock it, write config and manifest, yield the path.

    On exit the manifest gains `wall_s` and `status`: "ok", "interrupted" (with `signal`,
    "SIGINT" for Ctrl-C or "SIGTERM") or "failed: …", and the folder's lock is released.
    Inside, SIGTERM raises `Terminated`. JAX's backends are started (`environment`) before the
    folder is made, so that a platform that cannot start here leaves none.

    Args:
      verb: the CLI verb, for the default folder name.
      out: the folder, or None for `default_run_dir(verb)`.
      config: a `hexjax.config.Config` (dumped as `config.yaml`), or None.
      seed: the run's PRNG seed, if any.
      argv: the command line; `sys.argv` if None.
      force: write over a finished run in `out`, its saved progress cleared.
      resume: continue the (unfinished) run in `out`; the manifest records what it resumes.

    Raises:
      InputError: see `check_run_directory` and `lock_folder`; a JAX platform that cannot
        start (`hexjax.runtime.platforms.start`).
    """
    path = Path(out) if out is not None else default_run_dir(verb)
    check_run_directory(path, force=force, resume=resume)
    where = environment()
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:  # a file on the way, no permission
        raise InputError(f"cannot make the run folder {path}: {err}") from None
    with lock_folder(path):
        check_run_directory(path, force=force, resume=resume)  # again, now that it is ours
        if force:
            saved.clear_progress(path)
        with _manifest(path, verb, config, where, seed, argv, resume):
            yield path


@contextlib.contextmanager
def _manifest(path: Path, verb: str, config, where: dict, seed, argv, resume: bool):
    """`run_directory`'s config and manifest, written at the start and at the end."""
    previous = read_manifest(path) if resume else None
    if config is not None:
        config.dump(path / "config.yaml")
    start, command = time.time(), list(sys.argv if argv is None else argv)
    started_with = (previous or {}).get("command") or command  # a resume keeps the first one
    manifest = {
        "command": started_with,
        "verb": verb,
        **where,
        "seed": seed,
        "start_time": dt.datetime.fromtimestamp(start, dt.timezone.utc).isoformat(),
        "wall_s": None,
        "status": "running",
    }
    if previous is not None:
        manifest["resumes"] = {k: previous.get(k) for k in ("start_time", "status", "signal")}
        manifest["resumed_with"] = command
    write_json(path / MANIFEST, manifest)
    ending: dict[str, Any] = {"status": "failed"}
    try:
        with terminate_on_sigterm():
            yield
        ending = {"status": "ok"}
    except KeyboardInterrupt:
        ending = {"status": "interrupted", "signal": "SIGINT"}
        raise
    except Terminated:
        ending = {"status": "interrupted", "signal": "SIGTERM"}
        raise
    except BaseException as err:
        ending = {"status": f"failed: {type(err).__name__}: {err}"}
        raise
    finally:
        manifest.update(wall_s=time.time() - start, **ending)
        write_json(path / MANIFEST, manifest)
