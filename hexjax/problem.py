"""The box-bounded problem MOPSO (`hexjax.mopso`) optimises, and its evaluation.

`Problem` is what to minimise: one candidate's objectives and total constraint violation,
within box bounds. `evaluate` computes a batch of candidates as `hexjax.mopso.run` does: the
active rows gathered to the front, in `jax.vmap` batches, dealt out over devices
(`jax.shard_map`), NaN objectives made infeasible. `Points` holds candidates with their
evaluations, the rows of the swarm and of the repository (`hexjax.archive`).
"""

import dataclasses
import functools
from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["Points", "Problem", "evaluate"]


@functools.partial(
    jax.tree_util.register_dataclass,
    data_fields=["lower", "upper"],
    meta_fields=["evaluate", "batch_size", "n_devices"],
)
@dataclasses.dataclass(frozen=True)
class Problem:
    """A box-bounded problem.

    ``evaluate`` is static metadata, hashed by identity under jit: reuse one function
    object per problem and `run` compiles once.

    Attributes:
      evaluate: one candidate ``x (d,)`` to ``(f (m,), cv ())``: objectives, all minimised,
        and total constraint violation (0 when feasible). NaN objectives count as +inf and
        make the candidate infeasible; NaN violation counts as +inf.
      lower: (d,) lower bounds of the decision variables.
      upper: (d,) upper bounds.
      batch_size: candidates evaluated together (one `jax.vmap`), batch after batch; None
        vmaps the whole swarm at once. Small batches suit expensive evaluations with large
        intermediates (they stay in cache); None suits cheap ones.
      n_devices: the candidates are dealt out over the first ``n_devices`` of
        `jax.devices()`, each evaluating its share (`jax.shard_map`); 1 evaluates on the
        default device. On a CPU split into one device per core
        (`hexjax.xla_cpu.one_device_per_core`) this puts every core to work.
    """

    evaluate: Callable[[jax.Array], tuple[jax.Array, jax.Array]]
    lower: jax.Array
    upper: jax.Array
    batch_size: int | None = None
    n_devices: int = 1

    def __post_init__(self):
        if not 1 <= self.n_devices <= jax.device_count():
            raise ValueError(
                f"n_devices {self.n_devices}: between 1 and the {jax.device_count()} devices"
            )


class Points(NamedTuple):
    """Candidates with their evaluations."""

    x: jax.Array  # (k, d) decision vectors
    f: jax.Array  # (k, m) objectives, +inf where NaN
    cv: jax.Array  # (k,) total constraint violation, 0 when feasible


def _evaluate_front(
    evaluate_one: Callable, rows: jax.Array, active: jax.Array, batch_size: int
) -> tuple[jax.Array, jax.Array]:
    """``(f (r, m), cv (r,))`` of ``rows (r, d)`` whose ``active (r,)`` rows come first.

    Batches of ``batch_size`` rows, one `jax.vmap` each, in a loop that stops after the last
    active batch; rows not reached keep +inf. (A loop bound, not a `jax.lax.cond` per
    batch: XLA:CPU ran the evaluation inside a conditional 1.6x slower.)
    """
    f_shape, cv_shape = jax.eval_shape(evaluate_one, rows[0])

    def one_batch(i, results):
        f, cv = results
        start = i * batch_size
        f_batch, cv_batch = jax.vmap(evaluate_one)(
            jax.lax.dynamic_slice_in_dim(rows, start, batch_size)
        )
        return (
            jax.lax.dynamic_update_slice_in_dim(f, f_batch, start, 0),
            jax.lax.dynamic_update_slice_in_dim(cv, cv_batch, start, 0),
        )

    unevaluated = (
        jnp.full(rows.shape[:1] + f_shape.shape, jnp.inf, f_shape.dtype),
        jnp.full(rows.shape[:1], jnp.inf, cv_shape.dtype),
    )
    n_active = -(-jnp.sum(active, dtype=jnp.int32) // batch_size)
    return jax.lax.fori_loop(0, n_active, one_batch, unevaluated)


def evaluate(
    problem: Problem,
    x: jax.Array,
    active: jax.Array | None = None,
    batch_size: int | None = None,
) -> Points:
    """Evaluates the rows of ``x (k, d)`` where ``active (k,)`` holds, as `run` does.

    ``batch_size`` rows at a time (default: the problem's, or all ``k`` when it has none);
    every row when ``active`` is None.

    Active rows are gathered to the front and dealt out in turn over ``problem.n_devices``
    devices, so each gets an even share; the cost follows the active count (a few mutants
    late in a run), not ``k``. NaN objectives become +inf and make the row infeasible, NaN
    violation counts as +inf; inactive rows get +inf for both.
    """
    k, d = x.shape
    active = jnp.ones(k, bool) if active is None else active
    batch_size = batch_size or problem.batch_size or k
    n_devices = problem.n_devices
    n_rows = -(-k // (batch_size * n_devices)) * batch_size * n_devices
    order = jnp.argsort(~active, stable=True)
    # Row i of the sorted, padded rows goes to device i mod n_devices.
    rows = jnp.pad(x[order], ((0, n_rows - k), (0, 0)), mode="edge")
    rows = rows.reshape(-1, n_devices, d).swapaxes(0, 1)
    on = jnp.pad(active[order], (0, n_rows - k)).reshape(-1, n_devices).T

    def on_each_device(rows, on):
        f, cv = _evaluate_front(problem.evaluate, rows[0], on[0], batch_size)
        return f[None], cv[None]

    if n_devices > 1:
        mesh = jax.sharding.Mesh(np.asarray(jax.devices()[:n_devices]), ("devices",))
        spec = jax.sharding.PartitionSpec("devices")
        # Purely local work, no collectives: nothing for the varying-axes check to check.
        on_each_device = jax.shard_map(
            on_each_device, mesh=mesh, in_specs=spec, out_specs=spec, check_vma=False
        )
    f, cv = on_each_device(rows, on)
    inverse = jnp.zeros_like(order).at[order].set(jnp.arange(k))
    f = f.swapaxes(0, 1).reshape(n_rows, -1)[inverse]
    cv = cv.T.reshape(n_rows)[inverse]
    unusable = jnp.isnan(f) | ~active[:, None]
    broken = jnp.any(unusable, axis=1) | jnp.isnan(cv)
    return Points(x, jnp.where(unusable, jnp.inf, f), jnp.where(broken, jnp.inf, cv))
