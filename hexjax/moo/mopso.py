"""Multi-objective particle swarm optimisation, one compiled scan per run (SPEC §5).

The swarm and its iteration (Coello's MOPSO as the thesis ran it, or MOPSO-CD's archive)
are `hexjax.moo.swarm`'s; this module runs them: `run_batch` runs a batch of problems (their
data stacked along a leading axis) as one program: `step` vmapped over the problems, scanned
in chunks of one jitted function, with a call back to the host between chunks (progress,
checkpoints); under the vmap, `evaluate` gathers the active candidates of every problem and
deals them out over the devices together. `run` is a batch of one. A `State` converted to
numpy and passed back as ``run(..., state=...)`` resumes bit-identically.

The names a run needs are re-exported here: the swarm's (`Sizes`, `Params`, `State`, `init`,
`step`, the checkpoint arrays), `hexjax.moo.problem`'s (`Problem`, `Points`, `evaluate`) and
`hexjax.moo.archive`'s (`Repository`, `ARCHIVES`).
"""

import functools
from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hexjax.moo.archive import ARCHIVES, Repository
from hexjax.moo.problem import Points, Problem, evaluate
from hexjax.moo.swarm import Params, Sizes, State, init, state_arrays, state_from_arrays, step
from hexjax.runtime import sharding

__all__ = [
    "ARCHIVES",
    "History",
    "Params",
    "Points",
    "Problem",
    "Repository",
    "Result",
    "Sizes",
    "State",
    "evaluate",
    "init",
    "run",
    "run_batch",
    "state_arrays",
    "state_from_arrays",
    "step",
]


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


@functools.partial(jax.jit, static_argnames="length")
def _run_chunks(
    problems: Problem, params: Params, states: State, length: int
) -> tuple[State, History]:
    """``length`` iterations of every problem of a batch (leading axis P) in one scan each,
    vmapped; iterations past ``params.n_iterations`` are no-ops."""

    def body(state, _, problem):
        state = step(problem, params, state)
        feasible = jnp.mean(state.swarm.cv <= 0, dtype=state.swarm.cv.dtype)
        return state, History(jnp.sum(state.repository.valid, dtype=jnp.int32), feasible)

    def one(problem, state):
        return jax.lax.scan(functools.partial(body, problem=problem), state, length=length)

    return jax.vmap(one)(problems, states)


@functools.partial(jax.jit, static_argnames="sizes")
def _init_batch(
    problems: Problem, keys: jax.Array, sizes: Sizes, params: Params, live: jax.Array
) -> State:
    """`init` of every problem of a batch, each with its key (leading axis P)."""
    return jax.vmap(lambda p, k, on: init(p, k, sizes, params, on))(problems, keys, live)


def _lane(tree, index: int):
    return jax.tree.map(lambda a: a[index], tree)


def run_batch(
    problems: Problem,
    keys: jax.Array | None,
    n_particles: int = 200,
    n_repository: int = 100,
    n_iterations: int = 200,
    *,
    live: jax.Array | None = None,
    callback: Callable[[int, State], None] | None = None,
    chunk: int = 10,
    states: State | None = None,
    programs: Callable | None = None,
    **params,
) -> list[Result]:
    """Runs MOPSO on a batch of P problems at once, ``chunk`` iterations per device call.

    Each problem has its own key, swarm and repository; the batch is one vmapped program,
    whose evaluations gather the active candidates of all problems and deal them out over
    the devices together (`evaluate`). The chunk function compiles once per kind of problem
    (its ``evaluate``), P, sizes and ``chunk`` (a shorter last chunk is padded with no-op
    iterations): new data (another target, another model) reuses it. A problem's result
    depends on its own data and key only, not on the others in the batch.

    Args:
      problems: the problems, every data leaf with a leading axis P (e.g. stacked with
        ``jax.tree.map(lambda *a: jnp.stack(a), *problems)``).
      keys: (P, …) PRNG keys, typed or raw; ignored when resuming.
      n_particles: swarm size; ignored when resuming.
      n_repository: repository capacity; ignored when resuming.
      n_iterations: total iterations of every run (also sets the mutation schedule).
      live: (P,) bool, the problems to solve (default all); the others are placeholders,
        never evaluated (padding of a batch of fixed size).
      callback: called on the host as ``callback(iterations_done, states)`` after each
        chunk, e.g. to report progress or save ``state_arrays(states)``.
      chunk: iterations per device call.
      states: batched states from a previous run or callback (numpy arrays are fine), to
        resume.
      programs: runs the two programs as ``programs(name, fn, *args)`` (returning
        ``fn(*args)``), e.g. through a `hexjax.runtime.program_cache.ProgramCache` that adds the
        problems' kind to the name (P is in the arguments' shapes); None: `jax.jit`.
      **params: `Params` fields other than ``n_iterations``.

    Returns:
      One `Result` a problem, in order (placeholders included).
    """
    params = Params(n_iterations=n_iterations, **params)
    call = programs or (lambda name, fn, *args: fn(*args))
    n_problems = problems.lower.shape[0]
    # Every input laid out as the chunks leave the state (replicated over the problems'
    # devices, which may span processes), so that a resumed run reuses their compilation.
    grid = sharding.mesh(problems.n_devices)
    problems = sharding.put(problems, grid, batched=False)
    if states is None:
        if jnp.issubdtype(keys.dtype, jax.dtypes.prng_key):
            keys = jax.random.key_data(keys)
        live = np.ones(n_problems, bool) if live is None else np.asarray(live, bool)
        keys, live = sharding.put((keys, live), grid, batched=False)
        sizes = Sizes(n_particles, n_repository)

        def start(problems, keys, params, live):
            return _init_batch(problems, keys, sizes, params, live)

        states = call(f"mopso.init_batch {sizes}", start, problems, keys, params, live)
    else:
        states = sharding.put(states, grid, batched=False)
    chunks = [History(np.zeros((n_problems, 0), np.int32), np.zeros((n_problems, 0)))]
    while (done := int(np.min(sharding.fetch(states.iteration)))) < n_iterations:
        iterations = functools.partial(_run_chunks, length=chunk)
        states, history = call(f"mopso.chunks {chunk}", iterations, problems, params, states)
        n_run = n_iterations - done
        chunks.append(History(*[h[:, :n_run] for h in sharding.fetch(history)]))
        if callback is not None:
            callback(int(np.min(sharding.fetch(states.iteration))), states)
    valid = sharding.fetch(states.repository.valid)
    members = sharding.fetch(states.repository.members)
    evaluations = sharding.fetch(states.n_evaluations)
    history = {
        name: np.concatenate([getattr(c, name) for c in chunks], 1) for name in History._fields
    }
    return [
        Result(
            X=members.x[p][valid[p]],
            F=members.f[p][valid[p]],
            CV=members.cv[p][valid[p]],
            history={name: values[p] for name, values in history.items()},
            evaluations=int(evaluations[p]),
            state=_lane(states, p),
        )
        for p in range(n_problems)
    ]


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
    programs: Callable | None = None,
    **params,
) -> Result:
    """Runs MOPSO for ``n_iterations`` iterations, ``chunk`` iterations per device call.

    `run_batch` with a batch of one. The chunk function compiles once per problem kind,
    sizes and ``chunk`` (a shorter last chunk is padded with no-op iterations), and is
    reused across calls.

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
      programs: as `run_batch`'s.
      **params: `Params` fields other than ``n_iterations``.

    Returns:
      The final repository and diagnostics; see `Result`.
    """
    batch = functools.partial(jax.tree.map, lambda a: jnp.asarray(a)[None])
    if key is not None and jnp.issubdtype(key.dtype, jax.dtypes.prng_key):
        key = jax.random.key_data(key)
    (result,) = run_batch(
        batch(problem),
        None if key is None else batch(key),
        n_particles,
        n_repository,
        n_iterations,
        callback=None
        if callback is None
        else lambda done, states: callback(done, _lane(states, 0)),
        chunk=chunk,
        states=None if state is None else batch(state),
        programs=programs,
        **params,
    )
    return result
