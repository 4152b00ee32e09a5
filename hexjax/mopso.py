"""Multi-objective particle swarm optimisation, one compiled scan per run (SPEC §5).

C. A. Coello Coello, G. Toscano Pulido and M. Salazar Lechuga, "Handling multiple
objectives with particle swarm optimization", IEEE Transactions on Evolutionary
Computation 8(3):256-279, 2004.

The algorithm follows the widespread MATLAB implementation of that paper (Yarpiz,
M. K. Heris), whose parameters the thesis used (Table 5-3): an external repository of
non-dominated solutions on an adaptive grid, leaders drawn by roulette over grid cells
(sparser cells likelier), crowded cells thinned by roulette when the repository is full,
Coello's shrinking one-dimension mutation, and the velocity update of Eq. 3-21 with
clamping and velocity reversal at the bounds. Constraints enter through constraint
domination (Deb): feasible beats infeasible, the smaller total violation wins between
infeasible candidates, Pareto dominance decides between feasible ones.

``archive="crowding"`` swaps the grid for the archive of MOPSO-CD (C. R. Raquel and
P. C. Naval, "An effective use of crowding distance in multiobjective particle swarm
optimization", GECCO 2005): a full repository loses its most crowded member (NSGA-II's
crowding distance) one at a time, and leaders are drawn uniformly from its least crowded
``leader_fraction`` (5 %, against the paper's 10 %: measured a higher hypervolume on every one
of ZDT1–3 and DTLZ2, `benchmarks/bench_mopso_peers.py`). Everything else (velocity, mutation,
personal bests, constraints) stays.

The layout follows evosax: `Sizes` holds the static array sizes, `Params` the scalar
hyperparameters (a pytree, so changing them does not recompile; only its ``archive`` choice
is static), `State` everything that
changes, passed explicitly through the pure functions `init` and `step`, with the PRNG key
inside. Every array has a fixed size; the repository is a fixed-capacity buffer with a
validity mask. `run` scans `step` in chunks of one jitted function and calls back to the
host between chunks (progress, checkpoints). A `State` converted to numpy and passed back
as ``run(..., state=...)`` resumes bit-identically.
"""

import dataclasses
import functools
from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np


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


class Sizes(NamedTuple):
    """Static array sizes."""

    n_particles: int = 200  # nPop, swarm size
    n_repository: int = 100  # nRep, capacity of the non-dominated repository


ARCHIVES = ("grid", "crowding")


@functools.partial(
    jax.tree_util.register_dataclass,
    data_fields=[
        "n_iterations",
        "w",
        "w_damp",
        "c1",
        "c2",
        "n_grid",
        "alpha",
        "beta",
        "gamma",
        "mu",
        "leader_fraction",
    ],
    meta_fields=["archive"],
)
@dataclasses.dataclass(frozen=True)
class Params:
    """Hyperparameters; defaults are the thesis's Table 5-3 (= the MATLAB code's)."""

    n_iterations: int = 200  # MaxIt, sets the mutation schedule
    w: float = 0.5  # inertia weight
    w_damp: float = 0.99  # inertia damping factor per iteration
    c1: float = 1.0  # cognitive (personal best) acceleration coefficient
    c2: float = 2.0  # social (leader) acceleration coefficient
    n_grid: int = 7  # grid cells per objective
    alpha: float = 0.1  # grid inflation, fraction of the repository's range per side
    beta: float = 2.0  # leader selection pressure (sparse cells likelier)
    gamma: float = 2.0  # deletion selection pressure (crowded cells likelier)
    mu: float = 0.1  # mutation rate: probability (1 - it / (MaxIt - 1)) ** (1 / mu)
    leader_fraction: float = 0.05  # crowding archive: leaders from this least crowded share
    archive: str = "grid"  # "grid" (Coello 2004, the thesis) or "crowding" (MOPSO-CD)

    def __post_init__(self):
        if self.archive not in ARCHIVES:
            raise ValueError(f"archive {self.archive!r}: one of {', '.join(ARCHIVES)}")


class Points(NamedTuple):
    """Candidates with their evaluations."""

    x: jax.Array  # (k, d) decision vectors
    f: jax.Array  # (k, m) objectives, +inf where NaN
    cv: jax.Array  # (k,) total constraint violation, 0 when feasible


class Repository(NamedTuple):
    """Fixed-capacity archive of mutually non-dominated points."""

    members: Points  # (n_repository, ...) ; rows where ``valid`` is False are stale
    cell: jax.Array  # (n_repository, m) int32 grid cell per objective, 0 .. n_grid + 1
    valid: jax.Array  # (n_repository,) bool, which rows hold members


class State(NamedTuple):
    """Everything a run carries from one iteration to the next."""

    key: jax.Array  # (2,) uint32 raw PRNG key data, so the state round-trips through numpy
    iteration: jax.Array  # () int32, iterations completed
    n_evaluations: jax.Array  # () int32, evaluations so far, mutants of mutated particles included
    swarm: Points  # (n_particles, ...) current positions
    velocity: jax.Array  # (n_particles, d)
    best: Points  # (n_particles, ...) personal bests
    repository: Repository


class History(NamedTuple):
    """Per-iteration diagnostics, one entry per iteration."""

    repository_size: jax.Array  # () int32, members after the update
    feasible_fraction: jax.Array  # () fraction of the swarm that is feasible


class Result(NamedTuple):
    """Outcome of `run`, as numpy arrays (the final ``state`` is on the device)."""

    X: np.ndarray  # (k, d) decision vectors of the final repository
    F: np.ndarray  # (k, m) their objectives
    CV: np.ndarray  # (k,) their constraint violation
    history: dict[str, np.ndarray]  # `History` fields, (iterations run by this call,)
    evaluations: int  # objective evaluations in total, mutants included
    state: State  # final state; pass it back as ``run(..., state=...)`` to continue


def state_arrays(state: State) -> dict[str, np.ndarray]:
    """The state as numpy arrays named by their path (``".swarm.x"``…), e.g. for `np.savez`.

    `state_from_arrays` inverts it; the resumed state continues bit-identically.
    """
    leaves, _ = jax.tree_util.tree_flatten_with_path(state)
    return {jax.tree_util.keystr(path): np.asarray(leaf) for path, leaf in leaves}


def state_from_arrays(arrays) -> State:
    """The `State` of a mapping written by `state_arrays` (e.g. an opened `np.load` file)."""
    points = Points(0, 0, 0)
    layout = State(0, 0, 0, points, 0, points, Repository(points, 0, 0))
    paths, treedef = jax.tree_util.tree_flatten_with_path(layout)
    leaves = [np.asarray(arrays[jax.tree_util.keystr(path)]) for path, _ in paths]
    return jax.tree_util.tree_unflatten(treedef, leaves)


def constrained_dominates(
    fa: jax.Array, cva: jax.Array, fb: jax.Array, cvb: jax.Array
) -> jax.Array:
    """Whether a dominates b under Deb's constraint domination.

    Args:
      fa: (m,) objectives of a, minimised.
      cva: () total constraint violation of a (<= 0 means feasible).
      fb: (m,) objectives of b.
      cvb: () violation of b.

    Returns:
      () bool: Pareto dominance if both are feasible, otherwise ``cva < cvb`` (feasible
      beats infeasible; the smaller violation wins between infeasible ones).
    """
    pareto = jnp.all(fa <= fb) & jnp.any(fa < fb)
    return jnp.where((cva <= 0) & (cvb <= 0), pareto, cva < cvb)


def _dominance_matrix(f: jax.Array, cv: jax.Array) -> jax.Array:
    """(k, k) bool, ``[a, b]`` = a dominates b, for points ``f (k, m)``, ``cv (k,)``."""
    rows = jax.vmap(constrained_dominates, in_axes=(0, 0, None, None))
    return jax.vmap(rows, in_axes=(None, None, 0, 0), out_axes=1)(f, cv, f, cv)


def nondominated_mask(f: jax.Array, cv: jax.Array) -> jax.Array:
    """Which points no other point dominates (constraint domination).

    Args:
      f: (k, m) objectives, minimised.
      cv: (k,) total constraint violation.

    Returns:
      (k,) bool; exact duplicates are all kept.
    """
    return ~jnp.any(_dominance_matrix(f, cv), axis=0)


def _first_occurrences(points: Points, valid: jax.Array) -> jax.Array:
    """(k,) bool: valid rows whose (f, cv) no earlier valid row repeats exactly."""
    same = jnp.all(points.f[:, None, :] == points.f[None, :, :], axis=-1)
    same = same & (points.cv[:, None] == points.cv[None, :])
    k = valid.shape[0]
    earlier = jnp.arange(k)[None, :] < jnp.arange(k)[:, None]
    return valid & ~jnp.any(same & earlier & valid[None, :], axis=1)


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


def _where_rows(take_first: jax.Array, first: Points, second: Points) -> Points:
    """Row-wise choice between two `Points` of equal shapes by ``take_first (k,)``."""
    return jax.tree.map(
        lambda a, b: jnp.where(take_first.reshape((-1,) + (1,) * (a.ndim - 1)), a, b),
        first,
        second,
    )


def _prefer_new(key: jax.Array, new: Points, old: Points) -> jax.Array:
    """(k,) bool: ``new`` if it dominates ``old``, not if ``old`` dominates, else a coin."""
    dominates = jax.vmap(constrained_dominates)
    new_wins = dominates(new.f, new.cv, old.f, old.cv)
    old_wins = dominates(old.f, old.cv, new.f, new.cv)
    return new_wins | (~old_wins & jax.random.bernoulli(key, 0.5, new_wins.shape))


def _grid_cells(f: jax.Array, valid: jax.Array, n_grid: int, alpha: float) -> jax.Array:
    """Adaptive-grid cell of each point per objective.

    The grid spans the valid points' range inflated by ``alpha`` times the range on either
    side, ``n_grid`` equal cells per objective; cell 0 lies below it and ``n_grid + 1`` at
    or above its top (where a zero range puts everything).

    Args:
      f: (k, m) objectives.
      valid: (k,) bool, points that set the grid bounds.
      n_grid: cells per objective.
      alpha: inflation.

    Returns:
      (k, m) int32 cell indices in ``0 .. n_grid + 1``.
    """
    lowest = jnp.min(jnp.where(valid[:, None], f, jnp.inf), axis=0)
    highest = jnp.max(jnp.where(valid[:, None], f, -jnp.inf), axis=0)
    spread = highest - lowest
    bottom = lowest - alpha * spread
    width = (1 + 2 * alpha) * spread / n_grid
    index = jnp.floor((f - bottom[None, :]) / width[None, :]) + 1
    return jnp.where(jnp.isnan(index), n_grid + 1, jnp.clip(index, 0, n_grid + 1)).astype(jnp.int32)


def _same_cell(cell: jax.Array) -> jax.Array:
    """(k, k) bool, whether two points share a grid cell; ``cell (k, m)``."""
    return jnp.all(cell[:, None, :] == cell[None, :, :], axis=-1)


def _cell_roulette_logits(same_cell: jax.Array, valid: jax.Array, pressure: jax.Array) -> jax.Array:
    """Log-probabilities of picking each member by the two-stage grid roulette.

    The MATLAB code picks an occupied cell with probability ∝ ``exp(pressure · count)``,
    then a uniform member of it; a member's probability is therefore ∝
    ``exp(pressure · count) / count``, which is sampled here in one draw.

    Args:
      same_cell: (k, k) bool from `_same_cell`.
      valid: (k,) bool, current members.
      pressure: () ``-beta`` for leader selection, ``+gamma`` for deletion.

    Returns:
      (k,) unnormalised logits, -inf for non-members.
    """
    count = jnp.sum(same_cell & valid[None, :], axis=1)
    return jnp.where(valid, pressure * count - jnp.log(jnp.maximum(count, 1)), -jnp.inf)


def _truncate(
    key: jax.Array, same_cell: jax.Array, valid: jax.Array, capacity: int, gamma: jax.Array
) -> jax.Array:
    """Deletes members one at a time by crowded-cell roulette until ``capacity`` remain.

    As the MATLAB code's ``DeleteOneRepMemebr`` loop: cell counts shrink with each
    deletion, the grid itself is not recomputed.

    Args:
      key: PRNG key.
      same_cell: (k, k) bool from `_same_cell`.
      valid: (k,) bool, current members.
      capacity: members to keep at most.
      gamma: deletion pressure.

    Returns:
      (k,) bool, the members that remain.
    """

    def over_capacity(carry):
        return jnp.sum(carry[1]) > capacity

    def delete_one(carry):
        key, valid = carry
        key, draw = jax.random.split(key)
        victim = jax.random.categorical(draw, _cell_roulette_logits(same_cell, valid, gamma))
        return key, valid.at[victim].set(False)

    return jax.lax.while_loop(over_capacity, delete_one, (key, valid))[1]


def crowding_distance(f: jax.Array, valid: jax.Array) -> jax.Array:
    """NSGA-II crowding distance of the valid points (Deb et al. 2002).

    Per objective, the valid points sorted; each interior one gets the gap between its two
    neighbours over the objective's range, the two extremes +inf; summed over objectives.

    Args:
      f: (k, m) objectives.
      valid: (k,) bool, the points that count.

    Returns:
      (k,) distances, +inf at any extreme, -inf for invalid rows.
    """
    k = f.shape[0]
    n = jnp.sum(valid)
    order = jnp.argsort(jnp.where(valid[:, None], f, jnp.inf), axis=0)  # invalid rows last
    ranked = jnp.take_along_axis(f, order, axis=0)
    span = ranked[jnp.maximum(n - 1, 0)] - ranked[0]
    gaps = (ranked[2:] - ranked[:-2]) / jnp.where(span > 0, span, 1.0)[None, :]
    position = jnp.arange(k)[:, None]
    gaps = jnp.concatenate([jnp.zeros_like(gaps[:1]), gaps, jnp.zeros_like(gaps[:1])])
    extreme = (position == 0) | (position == n - 1)
    contribution = jnp.where(extreme, jnp.inf, jnp.where(position < n, gaps, 0.0))
    distance = jnp.zeros(k, f.dtype).at[order.ravel()].add(contribution.ravel())
    return jnp.where(valid, distance, -jnp.inf)


def _truncate_crowded(f: jax.Array, valid: jax.Array, capacity: int) -> jax.Array:
    """Deletes the most crowded member, crowding recomputed, until ``capacity`` remain.

    Args:
      f: (k, m) objectives.
      valid: (k,) bool, current members.
      capacity: members to keep at most.

    Returns:
      (k,) bool, the members that remain.
    """

    def delete_one(valid):
        distance = crowding_distance(f, valid)
        return valid.at[jnp.argmin(jnp.where(valid, distance, jnp.inf))].set(False)

    return jax.lax.while_loop(lambda v: jnp.sum(v) > capacity, delete_one, valid)


def _update_repository(
    key: jax.Array, repository: Repository, swarm: Points, params: Params
) -> Repository:
    """Repository ∪ swarm → non-dominated, deduplicated, regridded, thinned to capacity.

    Exact duplicates (same objectives and violation) keep their first occurrence, so an
    existing member wins over a swarm copy of it.
    """
    capacity = repository.valid.shape[0]
    merged = jax.tree.map(lambda a, b: jnp.concatenate([a, b]), repository.members, swarm)
    valid = jnp.concatenate([repository.valid, jnp.ones(swarm.cv.shape, bool)])
    # Stale rows get infinite violation, so they dominate nothing.
    nondominated = nondominated_mask(merged.f, jnp.where(valid, merged.cv, jnp.inf))
    valid = _first_occurrences(merged, valid & nondominated)
    cell = _grid_cells(merged.f, valid, params.n_grid, params.alpha)
    if params.archive == "grid":
        valid = _truncate(key, _same_cell(cell), valid, capacity, params.gamma)
    else:
        valid = _truncate_crowded(merged.f, valid, capacity)
    rows = jnp.argsort(~valid, stable=True)[:capacity]
    return Repository(jax.tree.map(lambda a: a[rows], merged), cell[rows], valid[rows])


def _select_leaders(key: jax.Array, repository: Repository, n: int, params: Params) -> jax.Array:
    """(n, d) leaders, one per particle: by sparse-cell roulette over the repository (grid),
    or uniformly among its ``leader_fraction`` least crowded members (crowding)."""
    if params.archive == "grid":
        logits = _cell_roulette_logits(_same_cell(repository.cell), repository.valid, -params.beta)
        return repository.members.x[jax.random.categorical(key, logits, shape=(n,))]
    distance = crowding_distance(repository.members.f, repository.valid)
    size = jnp.sum(repository.valid)
    top = jnp.maximum(jnp.ceil(params.leader_fraction * size), 1).astype(jnp.int32)
    ranks = jax.random.randint(key, (n,), 0, top)
    return repository.members.x[jnp.argsort(-distance, stable=True)[ranks]]


def _move(
    key: jax.Array,
    problem: Problem,
    params: Params,
    state: State,
    leaders: jax.Array,
) -> tuple[jax.Array, jax.Array]:
    """Velocity update (thesis Eq. 3-21) and bounds: clamp, and reverse where clamped.

    Returns:
      ``(x, v)``, each (n_particles, d).
    """
    x, v = state.swarm.x, state.velocity
    r1, r2 = jax.random.uniform(key, (2,) + x.shape, x.dtype)
    inertia = params.w * params.w_damp**state.iteration
    v = inertia * v + params.c1 * r1 * (state.best.x - x) + params.c2 * r2 * (leaders - x)
    x = x + v
    lower, upper = problem.lower[None, :], problem.upper[None, :]
    outside = (x < lower) | (x > upper)
    return jnp.clip(x, lower, upper), jnp.where(outside, -v, v)


def _mutate(
    key: jax.Array, x: jax.Array, probability: jax.Array, problem: Problem
) -> tuple[jax.Array, jax.Array]:
    """Coello's mutation: one random coordinate redrawn near its value, with ``probability``.

    The new value is uniform within ``probability`` times the coordinate's range of the old
    one, clipped to the bounds.

    Args:
      key: PRNG key.
      x: (n, d) positions.
      probability: () mutation probability, also the relative reach.
      problem: for the bounds.

    Returns:
      ``(mutants (n, d), mutated (n,) bool)``; rows not mutated are to be ignored.
    """
    key_apply, key_dim, key_value = jax.random.split(key, 3)
    n, d = x.shape
    mutated = jax.random.uniform(key_apply, (n,)) < probability
    dim = jax.random.randint(key_dim, (n,), 0, d)
    lower, upper = problem.lower[dim], problem.upper[dim]
    value = jnp.take_along_axis(x, dim[:, None], axis=1)[:, 0]
    reach = probability * (upper - lower)
    low, high = jnp.maximum(value - reach, lower), jnp.minimum(value + reach, upper)
    value = jax.random.uniform(key_value, (n,), x.dtype, low, high)
    return jnp.where(dim[:, None] == jnp.arange(d)[None, :], value[:, None], x), mutated


def _mutation_probability(
    iteration: jax.Array, n_iterations: jax.Array, mu: jax.Array
) -> jax.Array:
    """() ``(1 - it / (MaxIt - 1)) ** (1 / mu)`` for 0-based ``it``, as the MATLAB code."""
    progress = iteration / jnp.maximum(n_iterations - 1, 1)
    return jnp.maximum(1 - progress, 0.0) ** (1 / mu)


def init(problem: Problem, key: jax.Array, sizes: Sizes, params: Params) -> State:
    """Uniform random swarm at rest; personal bests are the start; repository from the swarm.

    Args:
      problem: the problem.
      key: PRNG key, typed or raw.
      sizes: static sizes.
      params: hyperparameters.

    Returns:
      The state before the first iteration.
    """
    if jnp.issubdtype(key.dtype, jax.dtypes.prng_key):
        key = jax.random.key_data(key)
    key, key_x, key_repository = jax.random.split(key, 3)
    shape = (sizes.n_particles, problem.lower.shape[0])
    x = jax.random.uniform(key_x, shape, minval=problem.lower[None], maxval=problem.upper[None])
    swarm = evaluate(problem, x)
    capacity = sizes.n_repository
    empty = Repository(
        members=jax.tree.map(lambda a: jnp.zeros((capacity,) + a.shape[1:], a.dtype), swarm),
        cell=jnp.zeros((capacity, swarm.f.shape[1]), jnp.int32),
        valid=jnp.zeros((capacity,), bool),
    )
    return State(
        key=key,
        iteration=jnp.zeros((), jnp.int32),
        n_evaluations=jnp.asarray(sizes.n_particles, jnp.int32),
        swarm=swarm,
        velocity=jnp.zeros_like(x),
        best=swarm,
        repository=_update_repository(key_repository, empty, swarm, params),
    )


def step(problem: Problem, params: Params, state: State) -> State:
    """One MOPSO iteration: leaders, move, evaluate, mutate, personal bests, repository.

    Args:
      problem: the problem.
      params: hyperparameters.
      state: state after ``state.iteration`` iterations.

    Returns:
      The state after one more iteration; ``state`` itself once ``params.n_iterations``
      are done (nothing is evaluated then: the padding of a shorter last chunk).
    """
    running = state.iteration < params.n_iterations
    key, key_leaders, key_move, key_mutate, key_accept, key_best, key_repository = jax.random.split(
        state.key, 7
    )
    n_particles = state.swarm.x.shape[0]
    leaders = _select_leaders(key_leaders, state.repository, n_particles, params)
    x, velocity = _move(key_move, problem, params, state, leaders)
    probability = _mutation_probability(state.iteration, params.n_iterations, params.mu)
    mutant_x, mutated = _mutate(key_mutate, x, probability, problem)
    # Moved particles and mutants in one call, so that the program holds the (expensive)
    # evaluation once; of the mutants only the mutated rows are computed.
    points = evaluate(
        problem,
        jnp.concatenate([x, mutant_x]),
        jnp.concatenate([jnp.ones_like(mutated), mutated]) & running,
        problem.batch_size or n_particles,
    )
    swarm = jax.tree.map(lambda a: a[:n_particles], points)
    mutants = jax.tree.map(lambda a: a[n_particles:], points)
    swarm = _where_rows(mutated & _prefer_new(key_accept, mutants, swarm), mutants, swarm)

    best = _where_rows(_prefer_new(key_best, swarm, state.best), swarm, state.best)
    following = State(
        key=key,
        iteration=state.iteration + 1,
        n_evaluations=state.n_evaluations + n_particles + jnp.sum(mutated, dtype=jnp.int32),
        swarm=swarm,
        velocity=velocity,
        best=best,
        repository=_update_repository(key_repository, state.repository, swarm, params),
    )
    # A select, not a `jax.lax.cond` around the step: XLA:CPU ran the evaluation inside a
    # conditional 1.6x slower.
    return jax.tree.map(lambda a, b: jnp.where(running, a, b), following, state)


@functools.partial(jax.jit, static_argnames="length")
def _run_chunk(
    problem: Problem, params: Params, state: State, length: int
) -> tuple[State, History]:
    """``length`` iterations in one scan; iterations past ``params.n_iterations`` are no-ops."""

    def body(state, _):
        state = step(problem, params, state)
        feasible = jnp.mean(state.swarm.cv <= 0, dtype=state.swarm.cv.dtype)
        return state, History(jnp.sum(state.repository.valid, dtype=jnp.int32), feasible)

    return jax.lax.scan(body, state, length=length)


_init = jax.jit(init, static_argnames="sizes")


def run(
    problem: Problem,
    key: jax.Array,
    n_particles: int = 200,
    n_repository: int = 100,
    n_iterations: int = 200,
    *,
    callback: Callable[[int, State], None] | None = None,
    chunk: int = 10,
    state: State | None = None,
    **params,
) -> Result:
    """Runs MOPSO for ``n_iterations`` iterations, ``chunk`` iterations per device call.

    The chunk function compiles once per problem, sizes and ``chunk`` (a shorter last
    chunk is padded with no-op iterations), and is reused across calls.

    Args:
      problem: the problem.
      key: PRNG key, typed or raw; ignored when resuming.
      n_particles: swarm size; ignored when resuming.
      n_repository: repository capacity; ignored when resuming.
      n_iterations: total iterations of the run (also sets the mutation schedule); a
        resumed run goes on until ``state.iteration`` reaches it.
      callback: called on the host as ``callback(iterations_done, state)`` after each
        chunk, e.g. to report progress or save ``jax.tree.map(np.asarray, state)``.
      chunk: iterations per device call.
      state: a state from a previous run or callback (numpy arrays are fine), to resume.
      **params: `Params` fields other than ``n_iterations``.

    Returns:
      The final repository and diagnostics; see `Result`.
    """
    params = Params(n_iterations=n_iterations, **params)
    if state is None:
        state = _init(problem, key, Sizes(n_particles, n_repository), params)
    chunks = [History(np.zeros(0, np.int32), np.zeros(0))]
    while (done := int(state.iteration)) < n_iterations:
        state, history = _run_chunk(problem, params, state, chunk)
        n_run = n_iterations - done
        chunks.append(History(*[np.asarray(h)[:n_run] for h in history]))
        if callback is not None:
            callback(int(state.iteration), state)
    valid = np.asarray(state.repository.valid)
    members = jax.tree.map(lambda a: np.asarray(a)[valid], state.repository.members)
    return Result(
        X=members.x,
        F=members.f,
        CV=members.cv,
        history={
            name: np.concatenate([getattr(c, name) for c in chunks]) for name in History._fields
        },
        evaluations=int(state.n_evaluations),
        state=state,
    )
