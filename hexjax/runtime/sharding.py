"""One batch axis laid out over devices: its `Mesh`, its padding, the map over device blocks.

Every batched computation of hexjax — the planner's candidate rows, the problems of a sweep,
the cells of a gain grid — splits a leading axis into one equal block a device, pads it to a
multiple of the device count, and runs the same per-block program on every device. The code
path is the same on one CPU device, on N forced CPU devices
(``XLA_FLAGS=--xla_force_host_platform_device_count=N`` or ``jax_num_cpu_devices``), on one
GPU or many, and over several processes after `jax.distributed.initialize` (``jax.devices()``
is then every process's devices; each process passes the whole host array to `put` and gets
the whole result from `fetch`).

`map_blocks` is `jax.shard_map` over the mesh's one axis: the blocks are independent unless
the mapped function gathers over `AXIS` (the polish's hypervolume ascent does), so a row's
result does not depend on the device count, only on the program each device runs on its
block. `dealt` deals rows out over the blocks in turn (an even share of the first rows each),
`map_dealt` maps over blocks so dealt, and `batch_loop` runs a block in batches up to its
last live row.
"""

import threading
import time
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jax.experimental import multihost_utils
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from hexjax.errors import InputError

__all__ = [
    "AXIS",
    "JOIN_TIMEOUT",
    "batch_loop",
    "dealt",
    "fetch",
    "join",
    "map_blocks",
    "map_dealt",
    "mesh",
    "pad",
    "padded_length",
    "put",
]

AXIS = "batch"  # the mesh's one axis


JOIN_TIMEOUT = 60.0  # s a process waits for the others to join, by default


def join(
    coordinator: str, n_processes: int, process_id: int, timeout: float = JOIN_TIMEOUT
) -> None:
    """Join a computation over several processes (hosts), before JAX's first computation.

    `jax.distributed.initialize` with CPU collectives by gloo (GPUs use NCCL): afterwards
    `jax.devices()` lists every process's devices, and `mesh` spans them all. JAX's wait for
    the other processes is deaf to Ctrl-C and ends, when they do not come, in a C++ abort;
    so it runs in a daemon thread, with a longer deadline of its own, while this thread waits
    for it in short slices that a Ctrl-C interrupts (`KeyboardInterrupt`) and gives up after
    ``timeout`` s. The process should then end (the daemon thread is still waiting).

    Args:
      coordinator: ``host:port`` of process 0, which every process can reach.
      n_processes: how many processes take part.
      process_id: this one's index, 0 … n_processes − 1.
      timeout: seconds to wait for every process to join.

    Raises:
      InputError: not every process joined within ``timeout`` s, or JAX refused to join.
    """
    jax.config.update("jax_cpu_collectives_implementation", "gloo")
    failure: list[BaseException] = []

    def initialize():
        try:
            jax.distributed.initialize(
                coordinator,
                num_processes=n_processes,
                process_id=process_id,
                initialization_timeout=int(timeout) + 600,  # never before ours
            )
        except Exception as err:  # handed to the waiting thread, which raises it as input
            failure.append(err)

    joining = threading.Thread(target=initialize, name="hexjax-join", daemon=True)
    joining.start()
    deadline = time.monotonic() + timeout
    while joining.is_alive() and time.monotonic() < deadline:
        joining.join(0.2)  # a slice: Ctrl-C raises KeyboardInterrupt here
    where = f"--coordinator {coordinator} (process {process_id} of {n_processes})"
    if joining.is_alive():
        raise InputError(
            f"{where}: the other processes did not join within {timeout:g} s; start every "
            "process with the same --coordinator and --processes, each with its own "
            "--process-id, or wait longer with --coordinator-timeout S"
        )
    if failure:
        raise InputError(f"{where}: could not join: {failure[0]}")


def mesh(n_devices: int | None = None) -> Mesh:
    """A 1-D mesh over the first ``n_devices`` of `jax.devices()` (None: all of them).

    Raises:
      ValueError: ``n_devices`` is not between 1 and the device count.
    """
    devices = jax.devices()
    n_devices = len(devices) if n_devices is None else n_devices
    if not 1 <= n_devices <= len(devices):
        raise ValueError(f"n_devices {n_devices}: between 1 and the {len(devices)} devices")
    return Mesh(np.asarray(devices[:n_devices]), (AXIS,))


def padded_length(n: int, multiple: int) -> int:
    """The least multiple of ``multiple`` that is ≥ ``n`` (and ≥ ``multiple``)."""
    return max(-(-n // multiple), 1) * multiple


def pad(tree: Any, length: int) -> Any:
    """Every leaf's leading axis padded to ``length`` by repeating its last row.

    Repeated rows are real inputs (no NaN, no zero divisors); callers drop their results.
    """

    def one(leaf):
        leaf = jnp.asarray(leaf)
        return jnp.pad(leaf, [(0, length - leaf.shape[0])] + [(0, 0)] * (leaf.ndim - 1), "edge")

    return jax.tree.map(one, tree)


def dealt(n_rows: int, n_devices: int) -> np.ndarray:
    """(n_rows,) rows dealt out in turn over ``n_devices`` equal blocks: block j holds rows j,
    j + n_devices, …; position p of the layout holds row ``dealt[p]``, and row r sits at
    ``np.argsort(dealt)[r]``. ``n_rows`` is a multiple of ``n_devices`` (`padded_length`)."""
    return np.arange(n_rows).reshape(-1, n_devices).T.reshape(-1)


def batch_loop(fn: Callable, rows: tuple, count: jax.Array, batch_size: int, results: Any) -> Any:
    """``results`` with the rows of each batch up to the one holding row ``count`` − 1 set to
    ``fn`` of that batch.

    The batches are ``batch_size`` rows of ``rows`` (a tuple of pytrees whose leaves share
    the leading axis, a multiple of ``batch_size`` long), ``fn(*batch)`` gives a pytree like
    ``results``'s with ``batch_size`` rows; a loop over them stops after the last batch
    holding one of the first ``count`` rows (a traced count: one program serves every
    count), the later rows keep ``results``.
    """

    def one_batch(i, results):
        start = i * batch_size
        batch = jax.tree.map(lambda a: jax.lax.dynamic_slice_in_dim(a, start, batch_size), rows)
        return jax.tree.map(
            lambda whole, part: jax.lax.dynamic_update_slice_in_dim(whole, part, start, 0),
            results,
            fn(*batch),
        )

    return jax.lax.fori_loop(0, -(-count // batch_size), one_batch, results)


def map_blocks(fn: Callable, grid: Mesh, n_batched: int | None = None) -> Callable:
    """``fn`` run on every device of ``grid`` on its block of the leading axis.

    Args:
      fn: a function of blocks: its first ``n_batched`` arguments are pytrees whose leaves
        have the leading axis, to be split into equal blocks (length a multiple of the device
        count, see `pad`); the rest are passed whole to every device. Its outputs have the
        block's leading axis and are concatenated along it.
      grid: the mesh (`mesh`).
      n_batched: how many leading arguments are split; None: all.

    Returns:
      The mapped function, to be called inside or as a `jax.jit`.
    """
    split, whole = PartitionSpec(AXIS), PartitionSpec()

    def mapped(*args):
        count = len(args) if n_batched is None else n_batched
        specs = tuple(split if i < count else whole for i in range(len(args)))
        # Local work, or gathers whose results every block then holds whole: the varying-axes
        # check has nothing to add.
        return jax.shard_map(fn, mesh=grid, in_specs=specs, out_specs=split, check_vma=False)(*args)

    return mapped


def map_dealt(fn: Callable, grid: Mesh, rows: tuple, length: int) -> Any:
    """``fn(*blocks, row)`` on every device of ``grid``, the rows dealt out in turn, its
    outputs back in row order.

    ``rows`` is a tuple of pytrees whose leaves share the leading axis (k rows); they are
    padded to ``length`` (a multiple of the device count, `padded_length`) and dealt out
    (`dealt`); ``row`` holds each block's row indices (padding rows: k and up). The outputs
    have the blocks' leading axis; their first k rows, in row order, are returned.
    """
    k = jax.tree.leaves(rows)[0].shape[0]
    deal = dealt(length, grid.devices.size)
    laid_out = jax.tree.map(lambda a: a[deal], pad(rows, length))
    outputs = map_blocks(fn, grid)(*laid_out, jnp.asarray(deal))
    position = np.argsort(deal)[:k]  # of each row in the layout
    return jax.tree.map(lambda a: a[position], outputs)


def put(tree: Any, grid: Mesh, batched: bool = True) -> Any:
    """Host arrays as global arrays on ``grid``: split along the leading axis, or replicated.

    Every process passes the same whole arrays and keeps the blocks of its own devices.
    """
    spec = PartitionSpec(AXIS) if batched else PartitionSpec()

    def one(leaf):
        host = np.asarray(leaf)
        sharding = NamedSharding(grid, spec)
        return jax.make_array_from_callback(host.shape, sharding, lambda index: host[index])

    return jax.tree.map(one, tree)


def fetch(tree: Any) -> Any:
    """Numpy copies of (possibly multi-process) global arrays, whole, on every process."""

    def one(leaf):
        if getattr(leaf, "is_fully_addressable", True):
            return np.asarray(leaf)
        return np.asarray(multihost_utils.process_allgather(leaf, tiled=True))

    return jax.tree.map(one, tree)
