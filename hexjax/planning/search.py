"""A planning problem and its MOPSO search (SPEC §4, §5, §8.1).

`make_planning` builds a `Planning` from a model, its limits and two poses: the MOPSO problem
at the search's fidelity and at full fidelity, with the data they take. A `Planning` is a
pytree (its program key static), so several stack along a leading axis (`stack`) and search
together: `search` runs such a batch as one program (`hexjax.moo.mopso.run_batch`), the
program a lone plan runs. What follows the search runs on the same batch as lanes: the
problems padded to `batch_problems` (`padded_lanes`), each stage one program over every lane
(`exact_rows`; `exact_fronts` re-evaluates the fronts at full fidelity), fed per-problem host
arrays by `lanes_of`. Their programs go through the `hexjax.runtime.program_cache`
(`programs`).
"""

import dataclasses
from collections.abc import Callable, Mapping, Sequence

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import ArrayLike, Float

from hexjax.errors import UnreachablePoseError
from hexjax.mechanism.dynamics import Model
from hexjax.mechanism.kinematics import check_reachable
from hexjax.moo import mopso
from hexjax.planning import candidate, trajectory
from hexjax.planning.settings import PlannerSettings, batch_problems, evaluation_batch
from hexjax.planning.trajectory import MotionLimits
from hexjax.runtime import program_cache, sharding
from hexjax.runtime.pytree import register_dataclass

__all__ = [
    "Planning",
    "evaluate_lanes",
    "exact_fronts",
    "exact_rows",
    "lanes_of",
    "make_planning",
    "padded_lanes",
    "programs",
    "search",
    "stack",
]


@register_dataclass
@dataclasses.dataclass(frozen=True)
class Planning:
    """A planning problem: from ``start`` to ``end`` on ``model`` within ``limits``.

    Every array may carry a leading batch axis P (`stack`), the same for all.

    Attributes:
      problem: the search's `mopso.Problem`, at the settings' fidelity.
      exact: the same at full fidelity (``n_samples``); ``problem`` when that is full.
      model: the dynamic model.
      limits: the motion limits.
      start: (6,) P_0, SI.
      end: (6,) P_e, SI.
      key: digest of what its programs depend on besides their arguments (`programs`).
    """

    problem: mopso.Problem
    exact: mopso.Problem
    model: Model
    limits: MotionLimits
    start: Float[ArrayLike, "*p 6"]
    end: Float[ArrayLike, "*p 6"]
    key: str = dataclasses.field(metadata=dict(static=True))


def make_planning(
    model: Model,
    limits: MotionLimits,
    start: Float[ArrayLike, "6"],
    end: Float[ArrayLike, "6"],
    settings: PlannerSettings,
    n_devices: int | None = None,
) -> Planning:
    """The planning problem from ``start`` to ``end`` (each (6,), SI) under ``settings``.

    The model, limits and poses are the problems' data (arguments), not constants: one
    compiled program serves every problem of these sizes, whatever its target or model.

    Args:
      model, limits: the dynamic model and the motion limits.
      start, end: (6,) P_0 and P_e, SI.
      settings: the planner's (its sample and node counts, batches and decision bounds).
      n_devices: devices the swarm is dealt out over; None: every device of JAX's default
        backend (on a CPU, one per core after `hexjax.runtime.xla_cpu.one_device_per_core`).

    Raises:
      UnreachablePoseError: a leg cannot reach the start or the end pose ("start: …").
    """
    start, end = np.asarray(start, float), np.asarray(end, float)
    for name, pose in (("start", start), ("target", end)):
        try:
            check_reachable(model.geometry, pose)
        except UnreachablePoseError as err:
            raise UnreachablePoseError(f"{name}: {err}") from None
    lower, upper = trajectory.decision_bounds(settings.increment, settings.interval)
    args = (model, limits, jnp.asarray(start), jnp.asarray(end), settings.n_samples, lower, upper)
    n_devices = jax.device_count() if n_devices is None else n_devices
    nodes = settings.quadrature_nodes if settings.fidelity == "low" else None
    exact = candidate.problem(
        *args, batch_size=evaluation_batch(settings, None), n_devices=n_devices
    )
    problem = exact
    if nodes is not None:
        problem = candidate.problem(
            *args,
            batch_size=evaluation_batch(settings, nodes),
            n_devices=n_devices,
            quadrature_nodes=nodes,
        )
    batches = (exact.batch_size, problem.batch_size, n_devices)
    key = program_cache.digest(settings.n_samples, lower, upper, batches, nodes)
    return Planning(problem, exact, model, limits, start, end, key)


def stack(plannings: Sequence[Planning]) -> Planning:
    """The plannings as one, every array with a leading axis P = ``len(plannings)``.

    Raises:
      ValueError: plannings of different kinds (another `Planning.key`: other sizes).
    """
    if len({p.key for p in plannings}) != 1:
        raise ValueError("the problems of a batch must be of one kind (the same Planning.key)")
    return jax.tree.map(lambda *a: jnp.stack(a), *plannings)


def programs(planning: Planning) -> Callable:
    """``call(name, fn, *args) -> fn(*args)`` for ``planning``'s programs: through the
    `hexjax.runtime.program_cache` where it serves (`hexjax.runtime.program_cache.default`),
    else directly (``fn`` jitted)."""
    cache = program_cache.default()
    if cache is None:
        return lambda name, fn, *args: fn(*args)
    return lambda name, fn, *args: cache(program_cache.digest(planning.key, name), fn, *args)


def padded_lanes(plannings: Planning, settings: PlannerSettings) -> Planning:
    """The P stacked problems as `batch_problems` lanes, the missing ones copies of the last
    (placeholders: their rows are inactive, their results dropped), so that every stage after
    the search runs one program whatever P, as the search does.

    Raises:
      ValueError: P is not between 1 and `batch_problems`.
    """
    count, size = plannings.start.shape[0], batch_problems(settings)
    if not 1 <= count <= size:
        raise ValueError(f"{count} problems: between 1 and batch_problems {size}")
    return sharding.pad(plannings, size)


def lanes_of(by_problem: Mapping[int, ArrayLike], n_lanes: int) -> np.ndarray:
    """(n_lanes, …) the arrays of some problems at their lanes (problem i at lane i, all of one
    shape), every other lane a copy of the first given: real inputs whose results are dropped.
    """
    filler = next(iter(by_problem.values()))
    return np.stack([by_problem.get(i, filler) for i in range(n_lanes)])


# The planning problems' evaluation of a fixed-size block of rows a lane (`mopso.evaluate`
# vmapped: the active rows of every lane gathered and dealt out over the devices together).
evaluate_lanes = jax.jit(jax.vmap(mopso.evaluate))


def exact_rows(lanes: Planning, x: np.ndarray, active: np.ndarray) -> mopso.Points:
    """The rows ``x (L, k, d)`` of the L ``lanes`` at full fidelity: ``f (L, k, m)`` and
    ``cv (L, k)``, the rows where ``active (L, k)`` holds evaluated (the others +inf), by one
    program whose cost follows the active rows, not L × k."""
    return programs(lanes)("exact lanes", evaluate_lanes, lanes.exact, x, active)


def exact_fronts(lanes: Planning, fronts: Sequence[mopso.Result]) -> list[mopso.Result]:
    """The final repositories of P problems' searches (P ≤ L, problem i at lane i of
    ``lanes``) with their objectives and violations at full fidelity.

    The fixed-size repositories go through one program (`exact_rows`; empty rows and
    placeholder lanes skipped), so that every front size and batch reuses it. A member the
    search found feasible may not be at full fidelity: its violation says so.
    """
    n_lanes = lanes.start.shape[0]
    repositories = [sharding.fetch(front.state.repository) for front in fronts]
    x = lanes_of(dict(enumerate(r.members.x for r in repositories)), n_lanes)
    valid = np.zeros(x.shape[:2], bool)
    valid[: len(fronts)] = [r.valid for r in repositories]
    points = sharding.fetch(exact_rows(lanes, x, valid))
    return [
        front._replace(F=points.f[i][valid[i]], CV=points.cv[i][valid[i]])
        for i, front in enumerate(fronts)
    ]


def search(
    plannings: Planning,
    keys: ArrayLike,
    settings: PlannerSettings,
    *,
    states: mopso.State | None = None,
    callback: Callable[[int, mopso.State], None] | None = None,
) -> list[mopso.Result]:
    """MOPSO on a batch of P ≤ `batch_problems` planning problems as one program.

    The batch always holds `batch_problems` problems, the missing ones placeholders (copies
    of the last, never evaluated), so that a problem's front is the same, bit for bit, alone
    or among others (a sweep's chunk).

    Args:
      plannings: the problems, stacked (`stack`): every array with a leading axis P.
      keys: (P,) typed or (P, 2) raw PRNG keys, one a problem; ignored with ``states``.
      settings: the budget and MOPSO's hyperparameters.
      states: the whole batch's states, to resume (as ``callback`` gets them).
      callback: as `mopso.run_batch`'s.

    Returns:
      The P fronts (at the search's fidelity), in order, in float64: with
      ``settings.search_dtype`` float32 the search runs on float32 problems and states (its
      programs compute in their data's float type), and its fronts are cast.
    """
    problems = padded_lanes(plannings, settings).problem
    count, size = plannings.start.shape[0], problems.lower.shape[0]
    if jnp.issubdtype(keys.dtype, jax.dtypes.prng_key):
        keys = jax.random.key_data(keys)
    if settings.search_dtype == "float32":  # the search computes in its data's float type
        problems, states = _floats_as(np.float32, (problems, states))
    hyper = dataclasses.asdict(settings.mopso)
    del hyper["n_iterations"]
    fronts = mopso.run_batch(
        problems,
        sharding.pad(keys, size),
        settings.n_particles,
        settings.n_repository,
        settings.n_iterations,
        live=np.arange(size) < count,
        callback=callback,
        chunk=settings.checkpoint_every,
        states=states,
        programs=programs(plannings),
        **hyper,
    )
    if settings.search_dtype == "float32":
        return [_float64_result(front) for front in fronts[:count]]
    return fronts[:count]


def _floats_as(dtype, tree):
    """``tree`` with its floating-point arrays as numpy arrays of ``dtype`` (the other
    leaves, and None, as they are)."""
    floating = lambda a: hasattr(a, "dtype") and np.issubdtype(a.dtype, np.floating)
    return jax.tree.map(lambda a: np.asarray(a, dtype) if floating(a) else a, tree)


def _float64_result(front: mopso.Result) -> mopso.Result:
    """A float32 search's `mopso.Result` with every floating-point array in float64: its
    state on the device (it may span processes), the rest in numpy."""
    upcast = lambda a: a.astype(jnp.float64) if jnp.issubdtype(a.dtype, jnp.floating) else a
    return front._replace(
        **_floats_as(np.float64, dict(X=front.X, F=front.F, CV=front.CV, history=front.history)),
        state=jax.tree.map(upcast, front.state),
    )
