"""The MOPSO swarm and one iteration of it (SPEC §5): `Sizes`, `Params`, `State`, `init`, `step`.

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
is static), `State` everything that changes, passed explicitly through the pure functions
`init` and `step`, with the PRNG key inside. Every array has a fixed size; the repository is
a fixed-capacity buffer with a validity mask. `state_arrays` and `state_from_arrays` convert
a `State` to named numpy arrays and back (checkpoints), bit-identically. `Problem`, `Points`
and `evaluate` are `hexjax.moo.problem`'s; the repository (dominance, both archives, leader
selection) is `hexjax.moo.archive`. The batched, chunked run is `hexjax.moo.mopso`.
"""

import dataclasses
import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hexjax.moo.archive import (
    ARCHIVES,
    Repository,
    constrained_dominates,
    select_leaders,
    update_repository,
)
from hexjax.moo.problem import Points, Problem, evaluate
from hexjax.runtime import sharding

__all__ = ["Params", "Sizes", "State", "init", "state_arrays", "state_from_arrays", "step"]


class Sizes(NamedTuple):
    """Static array sizes."""

    n_particles: int = 200  # nPop, swarm size
    n_repository: int = 100  # nRep, capacity of the non-dominated repository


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


class State(NamedTuple):
    """Everything a run carries from one iteration to the next."""

    key: jax.Array  # (2,) uint32 raw PRNG key data, so the state round-trips through numpy
    iteration: jax.Array  # () int32, iterations completed
    n_evaluations: jax.Array  # () int32, evaluations so far, mutants of mutated particles included
    swarm: Points  # (n_particles, ...) current positions
    velocity: jax.Array  # (n_particles, d)
    best: Points  # (n_particles, ...) personal bests
    repository: Repository


def state_arrays(state: State) -> dict[str, np.ndarray]:
    """The state as numpy arrays named by their path (``".swarm.x"``…), e.g. for `np.savez`.

    `state_from_arrays` inverts it; the resumed state continues bit-identically.
    """
    leaves, _ = jax.tree_util.tree_flatten_with_path(state)
    return {jax.tree_util.keystr(path): sharding.fetch(leaf) for path, leaf in leaves}


def state_from_arrays(arrays) -> State:
    """The `State` of a mapping written by `state_arrays` (e.g. an opened `np.load` file)."""
    points = Points(0, 0, 0)
    layout = State(0, 0, 0, points, 0, points, Repository(points, 0, 0))
    paths, treedef = jax.tree_util.tree_flatten_with_path(layout)
    leaves = [np.asarray(arrays[jax.tree_util.keystr(path)]) for path, _ in paths]
    return jax.tree_util.tree_unflatten(treedef, leaves)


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


def _update_repository(
    key: jax.Array, repository: Repository, swarm: Points, params: Params
) -> Repository:
    """`hexjax.moo.archive.update_repository` with the archive's fields of ``params``."""
    return update_repository(
        key,
        repository,
        swarm,
        archive=params.archive,
        n_grid=params.n_grid,
        alpha=params.alpha,
        gamma=params.gamma,
    )


def _select_leaders(key: jax.Array, repository: Repository, n: int, params: Params) -> jax.Array:
    """`hexjax.moo.archive.select_leaders` with the archive's fields of ``params``."""
    return select_leaders(
        key,
        repository,
        n,
        archive=params.archive,
        beta=params.beta,
        leader_fraction=params.leader_fraction,
    )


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
    inertia = (params.w * params.w_damp**state.iteration).astype(x.dtype)  # an int power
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
    mutated = jax.random.uniform(key_apply, (n,), x.dtype) < probability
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


def init(
    problem: Problem, key: jax.Array, sizes: Sizes, params: Params, live: jax.Array = True
) -> State:
    """Uniform random swarm at rest; personal bests are the start; repository from the swarm.

    Args:
      problem: the problem.
      key: PRNG key, typed or raw.
      sizes: static sizes.
      params: hyperparameters.
      live: () bool; False makes a placeholder (a batch's padding): nothing is evaluated and
        the run counts as finished, so `step` leaves it as it is.

    Returns:
      The state before the first iteration.
    """
    if jnp.issubdtype(key.dtype, jax.dtypes.prng_key):
        key = jax.random.key_data(key)
    key, key_x, key_repository = jax.random.split(key, 3)
    shape = (sizes.n_particles, problem.lower.shape[0])
    lower, upper = problem.lower[None], problem.upper[None]
    x = jax.random.uniform(key_x, shape, lower.dtype, minval=lower, maxval=upper)
    swarm = evaluate(problem, x, jnp.broadcast_to(live, shape[:1]))
    capacity = sizes.n_repository
    empty = Repository(
        members=jax.tree.map(lambda a: jnp.zeros((capacity,) + a.shape[1:], a.dtype), swarm),
        cell=jnp.zeros((capacity, swarm.f.shape[1]), jnp.int32),
        valid=jnp.zeros((capacity,), bool),
    )
    return State(
        key=key,
        iteration=jnp.where(live, 0, params.n_iterations).astype(jnp.int32),
        n_evaluations=jnp.where(live, sizes.n_particles, 0).astype(jnp.int32),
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
    probability = probability.astype(x.dtype)  # not the default float type of its int ratio
    mutant_x, mutated = _mutate(key_mutate, x, probability, problem)
    # Moved particles and mutants in one call, so that the program holds the (expensive)
    # evaluation once; of the mutants only the mutated rows are computed: a swarm's worth of
    # rows of each problem a batch (of every problem of a sweep together), unless the problem
    # sets its batch.
    points = evaluate(
        problem,
        jnp.concatenate([x, mutant_x]),
        jnp.concatenate([jnp.ones_like(mutated), mutated]) & running,
        problem_batch=n_particles,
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
