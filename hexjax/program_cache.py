"""Traced programs kept on disk, so that a repeated job neither traces nor lowers them.

JAX's persistent compilation cache (`hexjax.compilation_cache`) skips XLA's compilation of a
program seen before, but every process still traces the Python function to a jaxpr and
lowers it to StableHLO first: for the planner's programs, whose evaluation holds thousands
of operations, that is 2–8 s a program on a 2-core CPU, most of a warm run's fixed cost.
A `ProgramCache` exports each program once (`jax.export`, flat arrays in and out) and later
processes deserialize it; XLA then finds the compiled program in the compilation cache.

A program is named by the caller's key (everything its function closes over, or holds as
static arguments, that is not in the arrays passed to it), the shapes and dtypes of those
arrays, the device count, the JAX version and a digest of hexjax's source, so a change of any
of them exports a new program. Entries are written atomically; a missing or unreadable one
is exported again.
"""

import functools
import hashlib
import pickle
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import jax
import numpy as np
from jax import export

__all__ = ["ProgramCache", "default", "digest"]

_PACKAGE = Path(__file__).resolve().parent


@functools.lru_cache(maxsize=1)
def _source_digest() -> str:
    """Digest of every module of the hexjax package."""
    sha = hashlib.sha256()
    for path in sorted(_PACKAGE.rglob("*.py")):
        sha.update(path.relative_to(_PACKAGE).as_posix().encode())
        sha.update(path.read_bytes())
    return sha.hexdigest()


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
    None when that is off (`hexjax.compilation_cache.cache_compilations` turns it on); one
    object per directory, so that its loaded programs are reused."""
    directory = jax.config.jax_compilation_cache_dir
    return None if directory is None else _cache_in(str(Path(directory) / "programs"))


@functools.cache
def _cache_in(directory: str) -> "ProgramCache":
    return ProgramCache(directory)


class ProgramCache:
    """Exported programs in ``directory``, called in place of tracing their functions."""

    def __init__(self, directory: str | Path):
        self.directory = Path(directory)
        self._programs: dict[str, Callable] = {}

    def __call__(self, key: str, fn: Callable, *args):
        """``fn(*args)``, by the program exported under ``key`` for these arguments' shapes.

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
        name = digest(
            key,
            _structure(treedef),
            repr(avals),
            jax.__version__,
            jax.device_count(),
            _source_digest(),
        )
        program = self._programs.get(name)
        if program is None:
            program = self._programs[name] = self._load(name) or self._export(
                name, fn, treedef, leaves
            )
        return program(*leaves)

    def _load(self, name: str) -> Callable | None:
        try:
            blob = (self.directory / f"{name}.bin").read_bytes()
            exported, out_tree = pickle.loads(blob)
            exported = export.deserialize(bytearray(exported))
        except (OSError, ValueError, pickle.UnpicklingError, EOFError):
            return None
        return _caller(exported, out_tree)

    def _export(self, name: str, fn: Callable, treedef, leaves) -> Callable:
        out_trees = []

        def flat(*leaves):
            leaves_out, out_tree = jax.tree.flatten(fn(*jax.tree.unflatten(treedef, leaves)))
            out_trees.append(out_tree)
            return leaves_out

        exported = export.export(jax.jit(flat))(*leaves)
        self.directory.mkdir(parents=True, exist_ok=True)
        partial = self.directory / f"{name}.partial"
        partial.write_bytes(pickle.dumps((exported.serialize(), out_trees[0])))
        partial.replace(self.directory / f"{name}.bin")
        return _caller(exported, out_trees[0])


def _caller(exported: export.Exported, out_tree) -> Callable:
    """A jitted call of an exported program, on its device count, with pytree outputs."""
    mesh = jax.sharding.Mesh(np.asarray(jax.devices()[: exported.nr_devices]), ("devices",))
    replicated = jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec())
    call = jax.jit(
        exported.call,
        in_shardings=(replicated,) * len(exported.in_avals),
        out_shardings=replicated,
    )
    return lambda *leaves: jax.tree.unflatten(out_tree, call(*leaves))
