"""Compiled programs kept on disk: a repeated job neither traces, lowers nor compiles them.

JAX's persistent compilation cache (`hexjax.runtime.compilation_cache`) skips XLA's compilation of a
program seen before, but every process still traces the Python function to a jaxpr, lowers
it to StableHLO and hashes that for the cache's key first: for the planner's programs, whose
evaluation holds thousands of operations, that is 2–8 s a program on a 2-core CPU. A
`ProgramCache` keeps each program's executable (`jax.experimental.serialize_executable`;
flat arrays in and out) and, under the program's name, which executable it is; later
processes load and call it. (Loading an exported program instead, `jax.export`, still lowered
its call and looked it up in the compilation cache: a warm thesis-size `hexjax plan` took
12.4–12.8 s that way, 11.6–11.9 s loading executables; 2-core CPU, 2026-12-17.)

A program is named by the caller's key (everything its function closes over, or holds as
static arguments, that is not in the arrays passed to it), the shapes and dtypes of those
arrays, what its executable is built for (the devices' count, kind and platform version, the
machine type of `hexjax.runtime.compilation_cache.machine_key`, the JAX version, ``XLA_FLAGS``,
float64 on or off) and a digest of hexjax's source. A name not kept is traced and lowered;
the executable is keyed by a digest of the lowered program, so a new name whose program did
not change (an edit elsewhere in hexjax) loads the kept executable instead of compiling.
Entries are written atomically; a missing or unreadable one is made again.

Loading an executable is most of a warm job's fixed cost on a GPU (0.2–1.1 s each, growing
with its size; a lone `hexjax plan` loads five, 2.4 s on an H100), and loads run side by side
(the five in 1.15 s from five threads). So a cache notes, under the first program a process
calls, the names of the programs it called after it (`READ_AHEAD` at most, ``<name>.next``),
and a later process that starts with the same program loads those in background threads while
it runs the first.
"""

import contextlib
import functools
import hashlib
import os
import pickle
import re
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import jax
import numpy as np
from jax.experimental import serialize_executable

from hexjax.runtime import compilation_cache

__all__ = ["ProgramCache", "default", "digest"]

_PACKAGE = Path(__file__).resolve().parents[1]  # the hexjax package, not its runtime/
READ_AHEAD = 16  # programs noted after a process's first, to load ahead of their calls


@functools.lru_cache(maxsize=1)
def _source_digest() -> str:
    """Digest of every module of the hexjax package."""
    sha = hashlib.sha256()
    for path in sorted(_PACKAGE.rglob("*.py")):
        sha.update(path.relative_to(_PACKAGE).as_posix().encode())
        sha.update(path.read_bytes())
    return sha.hexdigest()


@functools.cache
def _build() -> tuple:
    """What an executable is built for besides its program: devices, machine, XLA and its
    options (all fixed once JAX's backend is up)."""
    device = jax.devices()[0]
    return (
        jax.__version__,
        jax.device_count(),
        device.device_kind,
        device.client.platform_version,
        compilation_cache.machine_key(),
        os.environ.get("XLA_FLAGS", ""),
        bool(jax.config.jax_enable_x64),
    )


def _structure(treedef) -> str:
    """A pytree structure's printed form, static fields included, functions without address."""
    return re.sub(r" at 0x[0-9a-f]+", "", str(treedef))


def digest(*parts: Any) -> str:
    """Hex digest of pytrees of strings, numbers and arrays: their structure (static fields
    included), and each leaf's value (an array's dtype, shape and bytes)."""
    leaves, treedef = jax.tree.flatten(parts)
    sha = hashlib.sha256(_structure(treedef).encode())
    for leaf in leaves:
        if isinstance(leaf, (str, int, float, bool)):
            sha.update(repr(leaf).encode())
        else:
            array = np.asarray(leaf)
            sha.update(f"{array.dtype}{array.shape}".encode())
            sha.update(array.tobytes())
    return sha.hexdigest()


def default() -> "ProgramCache | None":
    """The cache beside JAX's persistent compilation cache (``<its directory>/programs``), or
    None when that is off (`hexjax.runtime.compilation_cache.cache_compilations` turns it on) or the
    devices span several processes (an executable is kept for this process's devices); one
    object per directory, so that its loaded programs are reused."""
    directory = jax.config.jax_compilation_cache_dir
    if directory is None or jax.process_count() > 1:
        return None
    return _cache_in(str(Path(directory) / "programs"))


@functools.cache
def _cache_in(directory: str) -> "ProgramCache":
    return ProgramCache(directory)


class ProgramCache:
    """Compiled programs in ``directory``, called in place of tracing their functions."""

    def __init__(self, directory: str | Path):
        self.directory = Path(directory)
        self._programs: dict[str, Callable] = {}
        self._called: list[str] = []  # the names called, in the order of their first call
        self._loading: dict[str, Future] = {}  # loads ahead of their call (`_read_ahead`)

    def __call__(self, key: str, fn: Callable, *args):
        """``fn(*args)``, by the program compiled under ``key`` for these arguments' shapes.

        Args:
          key: names everything ``fn`` depends on besides ``args``, e.g. a `digest` of the
            constants it closes over and of the static arguments it is called with.
          fn: a function of pytrees of arrays, traceable by `jax.jit`.
          *args: its arguments. Their pytree structure is part of the program's name, static
            fields included by their printed form (functions without their address: name
            those in ``key``).
        """
        leaves, treedef = jax.tree.flatten(args)
        avals = [(np.shape(x), str(jax.numpy.result_type(x))) for x in leaves]
        name = digest(key, _structure(treedef), repr(avals), _build(), _source_digest())
        program = self._programs.get(name)
        if program is None:
            if not self._called:
                self._read_ahead(name)
            loading = self._loading.pop(name, None)
            loaded = self._load(name) if loading is None else loading.result()
            program = self._programs[name] = loaded or self._compile(name, fn, treedef, leaves)
            self._note_call(name)
        return program(*leaves)

    def _read_ahead(self, first: str) -> None:
        """Starts loading, in background threads, the programs noted under ``first``: those
        that the last process to start with it called next."""
        try:
            names = pickle.loads((self.directory / f"{first}.next").read_bytes())
        except _UNREADABLE:
            return
        names = [name for name in dict.fromkeys(names) if name != first]
        if names:
            pool = ThreadPoolExecutor(len(names), thread_name_prefix="hexjax-load")
            self._loading = {name: pool.submit(self._load, name) for name in names}
            pool.shutdown(wait=False)  # its threads end with their loads

    def _note_call(self, name: str) -> None:
        """Notes the first call of program ``name``: under the first program's name, the
        `READ_AHEAD` called after it, for the next process that starts with it."""
        self._called.append(name)
        first, *after = self._called
        if 0 < len(after) <= READ_AHEAD:
            _write(self.directory / f"{first}.next", after)

    def _load(self, name: str) -> Callable | None:
        """The program named ``name``, from its entry and its executable; None if either is
        missing or unreadable."""
        try:
            program, out_tree = pickle.loads((self.directory / f"{name}.bin").read_bytes())
            return _caller(self._executable(program), out_tree)
        except _UNREADABLE:
            return None

    def _executable(self, program: str) -> jax.stages.Compiled:
        """The executable of the lowered program of digest ``program``, loaded.

        Raises:
          One of `_UNREADABLE`: it is missing or unreadable.
        """
        blob = (self.directory / f"{program}.exe").read_bytes()
        executable, in_tree, out_tree, device_ids = pickle.loads(blob)
        by_id = {device.id: device for device in jax.devices()}
        devices = [by_id[i] for i in device_ids]
        return serialize_executable.deserialize_and_load(
            executable, in_tree, out_tree, execution_devices=devices
        )

    def _compile(self, name: str, fn: Callable, treedef, leaves) -> Callable:
        """Traces and lowers ``fn``; loads the executable of the same lowered program if one
        is kept (a program whose name changed, not its code), else compiles and keeps it."""
        out_trees = []

        def program(*leaves):
            leaves_out, out_tree = jax.tree.flatten(fn(*jax.tree.unflatten(treedef, leaves)))
            out_trees.append(out_tree)
            return leaves_out

        lowered = jax.jit(program, keep_unused=True).lower(*map(_without_layout, leaves))
        code = hashlib.sha256(lowered.as_text().encode()).hexdigest()
        try:
            compiled = self._executable(code)
        except _UNREADABLE:
            # Kept only if compiled here: a copy of an executable loaded from JAX's cache
            # lacks its machine code (jaxlib 0.9: "Function … not found" when it runs).
            with _not_in_compilation_cache(), _compilation_cache_hits() as hits:
                compiled = lowered.compile()
            kept = None if hits else _serialized(compiled)
            if kept is None:
                return _caller(compiled, out_trees[0])
            _write(self.directory / f"{code}.exe", kept)
        _write(self.directory / f"{name}.bin", (code, out_trees[0]))
        return _caller(compiled, out_trees[0])


# What a missing, truncated or foreign entry raises (XLA's error: an executable it cannot load).
_UNREADABLE = (
    OSError,
    ValueError,
    KeyError,
    pickle.UnpicklingError,
    EOFError,
    jax.errors.JaxRuntimeError,
)


def _serialized(compiled: jax.stages.Compiled) -> tuple | None:
    """The executable as `ProgramCache` keeps it, with its devices; None where the backend
    cannot serialize it (it is then compiled in each process)."""
    try:
        executable = serialize_executable.serialize(compiled)
    except (ValueError, NotImplementedError):
        return None
    return (*executable, [d.id for d in compiled.runtime_executable().local_devices()])


def _write(path: Path, entry: Any) -> None:
    """``entry`` pickled into ``path`` atomically (processes writing it at once each write
    their own partial file)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_suffix(f".{os.getpid()}.partial")
    partial.write_bytes(pickle.dumps(entry))
    partial.replace(path)


@contextlib.contextmanager
def _not_in_compilation_cache():
    """JAX's persistent compilation cache not written within the block (a compile-time
    threshold above any compile), so that it never holds the programs kept here; the
    threshold restored after it."""
    option = "jax_persistent_cache_min_compile_time_secs"
    threshold = getattr(jax.config, option)
    jax.config.update(option, float("inf"))
    try:
        yield
    finally:
        jax.config.update(option, threshold)


@contextlib.contextmanager
def _compilation_cache_hits():
    """The hits of JAX's persistent compilation cache within the block, a list."""
    hits = []

    def listen(event: str, **_) -> None:
        if event == "/jax/compilation_cache/cache_hits":
            hits.append(event)

    jax.monitoring.register_event_listener(listen)
    try:
        yield hits
    finally:
        jax.monitoring.unregister_event_listener(listen)


def _without_layout(leaf: Any) -> Any:
    """A `jax.Array` as the abstract value of its shape, dtype, weak type and sharding (where
    it is committed to its devices), without its memory layout; any other leaf as it is.

    The outputs of an executable loaded from the cache carry their layout in their abstract
    value (jax 0.12), and a program traced on them with a `lax.while_loop` refuses its own
    carry, whose layout is left to XLA ("carry input and carry output must have equal types …
    the layouts do not match"). Every array here has the default layout, so the compiled
    program takes them as they are.
    """
    if not isinstance(leaf, jax.Array):
        return leaf
    sharding = leaf.sharding if leaf.committed else None
    return jax.ShapeDtypeStruct(leaf.shape, leaf.dtype, sharding=sharding, weak_type=leaf.weak_type)


def _caller(compiled: jax.stages.Compiled, out_tree) -> Callable:
    """The compiled program's call, on its inputs placed as it was compiled for, with pytree
    outputs."""
    (placement, _) = compiled.input_shardings
    return lambda *leaves: jax.tree.unflatten(
        out_tree, compiled(*jax.device_put(leaves, placement))
    )
