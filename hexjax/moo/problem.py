"""The box-bounded problem MOPSO (`hexjax.moo.mopso`) optimises, and its evaluation.

`Problem` is what to minimise: one candidate's objectives and total constraint violation,
within box bounds, given the problem's data (a pytree of arrays: a changed value is new data,
not a new program). `evaluate` computes a batch of candidates as `hexjax.moo.mopso.run` does: the
active rows gathered to the front, in `jax.vmap` batches, dealt out over devices
(`hexjax.runtime.sharding`), NaN objectives made infeasible; vmapped over problems, it evaluates the
active rows of all of them together. `Points` holds candidates with their evaluations, the
rows of the swarm and of the repository (`hexjax.moo.archive`).
"""

import dataclasses
import functools
from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hexjax.runtime import sharding

__all__ = ["Points", "Problem", "evaluate"]


@functools.partial(
    jax.tree_util.register_dataclass,
    data_fields=["lower", "upper", "data"],
    meta_fields=["evaluate", "batch_size", "n_devices"],
)
@dataclasses.dataclass(frozen=True)
class Problem:
    """A box-bounded problem.

    ``evaluate`` is static metadata, hashed by identity under jit: reuse one function
    object for every problem of a kind (what differs between them goes in ``data``) and
    `run` compiles once.

    Attributes:
      evaluate: ``evaluate(data, x)``, one candidate ``x (d,)`` to ``(f (m,), cv ())``:
        objectives, all minimised, and total constraint violation (0 when feasible). NaN
        objectives count as +inf and make the candidate infeasible; NaN violation counts
        as +inf.
      lower: (d,) lower bounds of the decision variables.
      upper: (d,) upper bounds.
      data: the problem's data, a pytree of arrays passed to ``evaluate`` (None: none).
      batch_size: candidates evaluated together (one `jax.vmap`), batch after batch; None
        vmaps the whole swarm at once. Small batches suit expensive evaluations with large
        intermediates (they stay in cache); None suits cheap ones.
      n_devices: the candidates are dealt out over the first ``n_devices`` of
        `jax.devices()`, each evaluating its share (`hexjax.runtime.sharding.map_blocks`). On a CPU
        split into one device per core (`hexjax.runtime.xla_cpu.one_device_per_core`) this puts
        every core to work.
    """

    evaluate: Callable[[Any, jax.Array], tuple[jax.Array, jax.Array]]
    lower: jax.Array
    upper: jax.Array
    data: Any = None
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
    evaluate_one: Callable, rows: Any, active: jax.Array, batch_size: int
) -> tuple[jax.Array, jax.Array]:
    """``(f (r, m), cv (r,))`` of ``rows`` (a pytree of (r, …) leaves) whose ``active (r,)``
    rows come first.

    Batches of ``batch_size`` rows, one `jax.vmap` each, in a loop that stops after the last
    active batch; rows not reached keep +inf. (A loop bound, not a `jax.lax.cond` per
    batch: XLA:CPU ran the evaluation inside a conditional 1.6x slower.)
    """
    f_shape, cv_shape = jax.eval_shape(evaluate_one, *jax.tree.map(lambda a: a[0], rows))
    n_rows = active.shape[0]
    unevaluated = (
        jnp.full((n_rows,) + f_shape.shape, jnp.inf, f_shape.dtype),
        jnp.full((n_rows,), jnp.inf, cv_shape.dtype),
    )
    n_active = jnp.sum(active, dtype=jnp.int32)
    return sharding.batch_loop(jax.vmap(evaluate_one), rows, n_active, batch_size, unevaluated)


def _evaluate_problems(
    problem: Problem,
    x: jax.Array,
    active: jax.Array,
    batch_size: int | None,
    problem_batch: int | None,
) -> Points:
    """`evaluate` of P problems at once: ``problem`` with (P, …) leaves, ``x (P, k, d)``,
    ``active (P, k)``; the active rows of all of them gathered and dealt out together."""
    n_problems, k, d = x.shape
    n_devices = problem.n_devices
    rows, on = x.reshape(n_problems * k, d), active.reshape(n_problems * k)
    owner = jnp.repeat(jnp.arange(n_problems), k)
    batch_size = batch_size or n_problems * (problem_batch or k)
    n_rows = sharding.padded_length(n_problems * k, batch_size * n_devices)
    order = jnp.argsort(~on, stable=True)
    # Sorted row i goes to device i mod n_devices (an even share each): device j's block of
    # the layout holds sorted rows j, j + n_devices, …
    deal = sharding.dealt(n_rows, n_devices)
    layout = sharding.pad(order, n_rows)[deal]
    on_layout = jnp.pad(on[order], (0, n_rows - on.shape[0]))[deal]

    def on_each_device(rows, owner, on, data):
        def evaluate_one(row, owner):
            return problem.evaluate(jax.tree.map(lambda a: a[owner], data), row)

        return _evaluate_front(evaluate_one, (rows, owner), on, batch_size)

    grid = sharding.mesh(n_devices)
    f, cv = sharding.map_blocks(on_each_device, grid, n_batched=3)(
        rows[layout], owner[layout], on_layout, problem.data
    )
    # Row r sits at sorted position inverse[r], which the layout holds at np.argsort(deal).
    inverse = jnp.zeros_like(order).at[order].set(jnp.arange(order.shape[0]))
    position = jnp.asarray(np.argsort(deal))[inverse]
    f, cv = f[position], cv[position]
    unusable = jnp.isnan(f) | ~on[:, None]
    broken = jnp.any(unusable, axis=1) | jnp.isnan(cv)
    f, cv = jnp.where(unusable, jnp.inf, f), jnp.where(broken, jnp.inf, cv)
    return Points(x, f.reshape(n_problems, k, -1), cv.reshape(n_problems, k))


def evaluate(
    problem: Problem,
    x: jax.Array,
    active: jax.Array | None = None,
    batch_size: int | None = None,
    problem_batch: int | None = None,
) -> Points:
    """Evaluates the rows of ``x (k, d)`` where ``active (k,)`` holds, as `run` does.

    ``batch_size`` rows at a time (default: the problem's); where neither is set,
    ``problem_batch`` rows of each problem at a time (P × ``problem_batch`` under `jax.vmap`
    over P problems), or all rows at once. Every row when ``active`` is None.

    Active rows are gathered to the front and dealt out in turn over ``problem.n_devices``
    devices (`hexjax.runtime.sharding`), so each gets an even share; the cost follows the active
    count (a few mutants late in a run), not ``k``. NaN objectives become +inf and make the row
    infeasible, NaN violation counts as +inf; inactive rows get +inf for both.

    Under `jax.vmap` over problems (a sweep: ``problem.data`` and ``x`` with a leading axis P)
    the active rows of all P problems are gathered and dealt out together, each evaluated
    with its own problem's data, by the same program as one problem's: a row's result does
    not depend on the other rows, the other problems or the device count.
    """
    active = jnp.ones(x.shape[0], bool) if active is None else active
    batch_size = batch_size or problem.batch_size

    @jax.custom_batching.custom_vmap
    def one(problem, x, active):
        points = _evaluate_problems(
            *jax.tree.map(lambda a: a[None], (problem, x, active)), batch_size, problem_batch
        )
        return jax.tree.map(lambda a: a[0], points)

    @one.def_vmap
    def many(n_problems, in_batched, problem, x, active):
        def batched(leaf, is_batched):
            return leaf if is_batched else jnp.broadcast_to(leaf, (n_problems,) + leaf.shape)

        args = jax.tree.map(batched, (problem, x, active), tuple(in_batched))
        points = _evaluate_problems(*args, batch_size, problem_batch)
        return points, jax.tree.map(lambda _: True, points)

    return one(problem, x, active)
