"""The optimal path planner job (SPEC §4–§5, thesis Chapter 3.2 and 5.1).

`run` builds the planning problem of a config (`hexjax.jobs.plan_problem`), runs the
whole-swarm MOPSO with a checkpoint of its state every ``checkpoint_every`` iterations (at
low fidelity by default: quadrature on the knot spans, SPEC §8.1), re-evaluates the final
repository at full fidelity (``n_samples``; a member that fails there is infeasible),
polishes the front's feasible members by gradient when ``polish`` is on (climbs its
hypervolume for ``polish_hypervolume_steps``, fills its gaps with ``polish_gap_fill``), picks the
"average best" feasible member and re-checks it every ``check_step``
(`hexjax.jobs.plan_pick`), and writes the run directory (`hexjax.jobs.plan_outputs`:
``summary.json``, ``pareto.csv``, ``trajectory.csv``, the figures and ``report.html``) with:

- ``checkpoint.npz``: the latest MOPSO state, with the fingerprint of the run (`fingerprint`:
  its config and seed, `hexjax.files.saved`); `run` with ``resume=True`` continues from it and ends
  with exactly the front of an uninterrupted run, and refuses one another run saved.
"""

import time
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hexjax.config import Config, convert
from hexjax.files import saved
from hexjax.jobs import plan_outputs
from hexjax.jobs.plan_pick import Pick, check_capacity, choose, choose_polished
from hexjax.jobs.plan_polish import polish_front
from hexjax.jobs.plan_problem import (
    Planning,
    batch_problems,
    evaluate_rows,
    planning_problem,
    programs,
)
from hexjax.moo import mopso
from hexjax.planning.trajectory import OBJECTIVE_NAMES
from hexjax.runtime import sharding

CHECKPOINT = saved.CHECKPOINT


class Plan(NamedTuple):
    """Outcome of `run`."""

    front: mopso.Result  # the final repository and the run's history
    pick: Pick
    seed: int
    wall_s: float  # seconds of this call, compilation included
    summary: dict  # what summary.json holds


def exact_front(planning: Planning, front: mopso.Result) -> mopso.Result:
    """The final repository with its objectives and violations at full fidelity.

    The whole fixed-size repository goes through one program (its empty rows skipped), so
    that every front size reuses it. A member the search found feasible may not be at full
    fidelity: its violation says so.
    """
    repository = front.state.repository
    points = programs(planning)(
        "exact", evaluate_rows, planning.exact, repository.members.x, repository.valid
    )
    valid = np.asarray(repository.valid)
    return front._replace(F=np.asarray(points.f)[valid], CV=np.asarray(points.cv)[valid])


def solve_batch(
    plannings: list[Planning],
    seeds: list[int],
    spec,
    *,
    states: mopso.State | None = None,
    callback: Callable[[int, mopso.State], None] | None = None,
) -> list[mopso.Result]:
    """MOPSO on up to ``batch_problems(spec)`` planning problems as one batched program.

    The batch always holds that many problems, the missing ones placeholders
    (copies of the last, never evaluated), so that a problem's front is the same, bit for
    bit, alone (`run`) or among others (a sweep's chunk).

    Args:
      plannings: the problems (of one kind: the same `Planning.key`).
      seeds: their PRNG seeds.
      spec: the config's planner section (budget, MOPSO settings).
      states: the batch's states, to resume (then ``seeds`` are ignored).
      callback: as `mopso.run_batch`'s.

    Returns:
      The fronts of ``plannings`` (at the search's fidelity), in order, in float64: with
      ``spec.search_dtype`` float32 the search runs on float32 problems and states (its
      programs compute in their data's float type), and its fronts are cast.
    """
    count, size = len(plannings), batch_problems(spec)
    if not 1 <= count <= size:
        raise ValueError(f"{count} problems: between 1 and batch_problems {size}")
    if len({p.key for p in plannings}) != 1:
        raise ValueError("the problems of a batch must be of one kind (the same Planning.key)")
    problems = jax.tree.map(lambda *a: jnp.stack(a), *[p.problem for p in plannings])
    keys = jnp.stack([jax.random.key_data(jax.random.key(s)) for s in seeds])
    problems = sharding.pad(problems, size)
    if spec.search_dtype == "float32":  # the search computes in its data's float type
        problems, states = _floats_as(np.float32, (problems, states))
    fronts = mopso.run_batch(
        problems,
        sharding.pad(keys, size),
        spec.n_particles,
        spec.n_repository,
        spec.n_iterations,
        live=np.arange(size) < count,
        callback=callback,
        chunk=spec.checkpoint_every,
        states=states,
        programs=programs(plannings[0]),
        **convert.mopso_params(spec.mopso),
    )
    if spec.search_dtype == "float32":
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


class Conclusion(NamedTuple):
    """A search's front as reported and its pick (`conclude`)."""

    front: mopso.Result  # at full fidelity, polished when ``spec.polish``
    pick: Pick
    rejected: list[int]  # rows whose re-check failed before the pick (`choose`)
    fidelity: dict  # `_fidelity_summary`
    polished: dict | None  # `polish_front`'s summary and its pick's, None without polish


def conclude(planning: Planning, search: mopso.Result, spec) -> Conclusion:
    """A search's front at full fidelity (`exact_front`), polished (`polish_front`) when
    ``spec.polish``, and its pick re-checked every ``spec.check_step`` (`choose`,
    `choose_polished`): what `run` and a sweep's rows report."""
    front = exact_front(planning, search) if spec.fidelity == "low" else search
    capacity = check_capacity(spec)
    pick, rejected = choose(planning, front, spec.weights, spec.check_step, capacity)
    fidelity, polished = _fidelity_summary(front, search, spec), None
    if spec.polish:
        unpolished_f = front.F[pick.index]
        front, polished = polish_front(planning, front, spec)
        polished["unpolished_pick"] = dict(
            zip(OBJECTIVE_NAMES, pick.objectives.tolist(), strict=True)
        )
        pick, also_rejected, front = choose_polished(
            planning, front, pick, unpolished_f, spec.weights, spec.check_step, capacity
        )
        polished["rejected_at_check"] = also_rejected
    return Conclusion(front, pick, rejected, fidelity, polished)


def fingerprint(config: Config, seed: int) -> dict:
    """What a plan's checkpoint comes from: the resolved config (its planner's sizes in it)
    and the seed (`hexjax.files.saved.fingerprint`)."""
    return saved.fingerprint("plan", config, seed=seed)


def run(
    config: Config,
    out: str | Path,
    seed: int = 0,
    *,
    resume: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> Plan:
    """Plans the motion of ``config.planner`` and writes the run directory ``out``.

    Args:
      config: the validated config.
      out: existing run directory.
      seed: PRNG seed.
      resume: continue from ``out/checkpoint.npz`` (from the start if the run was stopped
        before its first checkpoint), which must be this config's and seed's.
      progress: called as ``progress(iterations_done, n_iterations)`` after each chunk of
        ``checkpoint_every`` iterations, once the checkpoint is written.

    Returns:
      The `Plan`.

    Raises:
      SavedFileError: with ``resume``, a checkpoint that is damaged or another run's
        (`hexjax.files.saved.load`), before any computation.
    """
    started = time.perf_counter()
    out = Path(out)
    spec, mark = config.planner, fingerprint(config, seed)
    state = None
    if resume and (out / CHECKPOINT).exists():
        state = mopso.state_from_arrays(saved.load(out / CHECKPOINT, mark))
    planning = planning_problem(config)

    def on_chunk(done: int, state: mopso.State) -> None:
        saved.save(out / CHECKPOINT, mopso.state_arrays(state), mark)
        if progress is not None:
            progress(done, spec.n_iterations)

    (search,) = solve_batch([planning], [seed], spec, states=state, callback=on_chunk)
    front, pick, rejected, fidelity, polished = conclude(planning, search, spec)
    wall_s = time.perf_counter() - started
    summary = plan_outputs.summarize(front, fidelity, polished, pick, rejected, seed, wall_s, spec)
    plan_outputs.write_run(out, planning, front, pick, summary)
    return Plan(front, pick, seed, wall_s, summary)


def _fidelity_summary(front: mopso.Result, search: mopso.Result, spec) -> dict:
    """How the search's objectives and feasibility compare with the full-fidelity ones."""
    summary = {"search": spec.fidelity, "search_dtype": spec.search_dtype}
    if spec.fidelity == "low":
        scale = np.where(front.F != 0, np.abs(front.F), 1.0)  # absolute where it is 0
        error = np.abs(search.F - front.F) / scale
        summary |= {
            "quadrature_nodes": spec.quadrature_nodes,
            "largest_relative_error": dict(
                zip(OBJECTIVE_NAMES, error.max(axis=0).tolist(), strict=True)
            ),
            "infeasible_at_full": np.flatnonzero((search.CV <= 0) & (front.CV > 0)).tolist(),
        }
    return summary
