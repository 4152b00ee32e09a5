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

- ``checkpoint.npz``: the latest MOPSO state and the seed; `run` with ``resume=True``
  continues from it and ends with exactly the front of an uninterrupted run.
"""

import functools
import time
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hexjax import archive, mopso, polish, sharding, trajectory
from hexjax.config import Config
from hexjax.dynamics import Model
from hexjax.indicators import hypervolume
from hexjax.jobs import convert, plan_outputs
from hexjax.jobs.plan_pick import Pick, check_capacity, choose, choose_polished
from hexjax.jobs.plan_problem import (
    Planning,
    batch_problems,
    planning_problem,
    polish_batch,
    programs,
)
from hexjax.trajectory import OBJECTIVE_NAMES, Margins, MotionLimits

CHECKPOINT = "checkpoint.npz"


class Plan(NamedTuple):
    """Outcome of `run`."""

    front: mopso.Result  # the final repository and the run's history
    pick: Pick
    seed: int
    wall_s: float  # seconds of this call, compilation included
    summary: dict  # what summary.json holds


_evaluate = jax.jit(mopso.evaluate)


def exact_front(planning: Planning, front: mopso.Result) -> mopso.Result:
    """The final repository with its objectives and violations at full fidelity.

    The whole fixed-size repository goes through one program (its empty rows skipped), so
    that every front size reuses it. A member the search found feasible may not be at full
    fidelity: its violation says so.
    """
    repository = front.state.repository
    points = programs(planning)(
        "exact", _evaluate, planning.exact, repository.members.x, repository.valid
    )
    valid = np.asarray(repository.valid)
    return front._replace(F=np.asarray(points.f)[valid], CV=np.asarray(points.cv)[valid])


# Least margins the polish keeps at low fidelity: of speed, acceleration and torque, the
# quadrature's instants saw up to 0.008, 0.047 and 0.025 more than 1000 samples
# (`benchmarks/bench_fidelity.py --interval 0.05 0.25`); the pose margins agreed.
POLISH_REQUIRED = Margins(0.0, 0.0, 0.0, 0.0, 0.0, 0.05, 0.05, 0.05)
POLISH_SETTINGS = dict(penalty=100.0, temperature=0.01)  # ρ on the violation, smooth max's T
# The polish's cost in low-fidelity evaluations as the search runs them, each rounded up from
# the median of `benchmarks/bench_plan.py --gradient-cost` on the 2-core CPU (2026-12-18, nine
# rounds; 2026-12-17's six gave 4.03 and 20.4): one gradient (as the job takes them,
# `polish_batch` rows at a time on each device: 5.28–7.83, median 5.48), one step of the
# hypervolume's climb (every row at once: 6.05–7.83, median 6.65) and one full-fidelity
# evaluation of a result (as `exact_front` runs it: 21.0–33.7, median 27.4).
GRADIENT_EVALUATIONS = 5.5
CLIMB_EVALUATIONS = 6.7
FULL_EVALUATIONS = 27.4


def _polish_cost(members: int, steps: int, per_step: float) -> float:
    """Evaluations-equivalent of ``members`` rows descended ``steps`` steps of ``per_step``
    evaluations each, then each evaluated at full fidelity."""
    return members * (steps * per_step + FULL_EVALUATIONS)


class _Descent(NamedTuple):
    """What the polish's descents evaluate a candidate with, a pytree of arrays."""

    model: Model
    limits: MotionLimits
    start: jax.Array  # (6,) P_0, SI
    end: jax.Array  # (6,) P_e, SI
    lower: jax.Array  # (d,) the decision's box
    upper: jax.Array  # (d,)
    required: Margins  # least margins at low fidelity (`POLISH_REQUIRED`)

    def evaluation(self, n_nodes: int) -> Callable:
        """``y (d,) -> (f (m,), cv ())`` at low fidelity (`trajectory.evaluate_quadrature`)."""
        return functools.partial(
            trajectory.evaluate_quadrature,
            *(self.model, self.limits, self.start, self.end, n_nodes),
            required=self.required,
        )


def _descent(planning: Planning) -> _Descent:
    """The planning problem's `_Descent`."""
    bounds = (planning.problem.lower, planning.problem.upper)
    return _Descent(
        planning.model, planning.limits, planning.start, planning.end, *bounds, POLISH_REQUIRED
    )


@functools.partial(jax.jit, static_argnames=("n_nodes", "steps", "batch_size", "n_devices"))
def _polish_members(
    descent, x, weights, lowest, spread, settings, count, *, n_nodes, steps, batch_size, n_devices
):
    """The first ``count`` rows of ``x (k, d)`` polished along their ``weights (k, m)``,
    ``batch_size`` at a time on each of ``n_devices``; see `hexjax.polish`."""
    return polish.polish(
        descent.evaluation(n_nodes),
        *(x, weights, descent.lower, descent.upper, lowest, spread, settings, steps),
        count=count,
        batch_size=batch_size,
        n_devices=n_devices,
    )


@functools.partial(jax.jit, static_argnames=("n_nodes", "steps", "n_devices"))
def _climb_members(
    descent, x, lowest, spread, learning_rate, penalty, count, *, n_nodes, steps, n_devices
):
    """The first ``count`` rows of ``x (k, d)`` moved together up their hypervolume (objectives
    normalised by ``lowest`` and ``spread``) on ``n_devices``; see `polish.ascend_hypervolume`."""
    return polish.ascend_hypervolume(
        descent.evaluation(n_nodes),
        *(x, descent.lower, descent.upper, lowest, spread, learning_rate, penalty, steps),
        count=count,
        n_devices=n_devices,
    )


def _with_exact(call: Callable, planning: Planning, y: jax.Array, rows: int) -> tuple:
    """``(y, f, cv)`` of the first ``rows`` rows of ``y (capacity, d)``, their objectives and
    violations at full fidelity (the ``exact`` program, the other rows skipped)."""
    points = call("exact", _evaluate, planning.exact, y, np.arange(y.shape[0]) < rows)
    return tuple(np.asarray(a)[:rows] for a in (y, points.f, points.cv))


def _padded(a: np.ndarray, rows: int) -> np.ndarray:
    """``a`` with its last row repeated to ``rows`` rows."""
    return np.concatenate([a, np.repeat(a[-1:], rows - a.shape[0], axis=0)])


def _polished(planning: Planning, spec, x, weights, lowest, spread, capacity: int):
    """``(y, f, cv)``: the rows of ``x (k, d)`` each polished along its ``weights (k, m)``
    (`_polish_members`, objectives normalised by ``lowest`` and ``spread``), at full fidelity.

    The rows go through the programs padded to ``capacity`` (the repository's), so that
    every polish of a planning problem runs the same two programs; both cost what the ``k``
    rows need, not ``capacity``. The polish deals them out over the devices the search
    evaluates on, each descending ``polish_batch(spec)`` rows at a time.
    """
    rows = x.shape[0]
    settings = polish.Settings(spec.polish_learning_rate, **POLISH_SETTINGS)
    steps, nodes, batch = spec.polish_steps, spec.quadrature_nodes, polish_batch(spec)
    devices = planning.problem.n_devices  # as the search evaluates
    call = programs(planning)
    y, _ = call(
        f"polish {nodes} {steps} {batch} {devices}",
        functools.partial(
            _polish_members, n_nodes=nodes, steps=steps, batch_size=batch, n_devices=devices
        ),
        _descent(planning),
        _padded(x, capacity),
        _padded(weights, capacity),
        lowest,
        spread,
        settings,
        np.asarray(rows),
    )
    return _with_exact(call, planning, y, rows)


def _nondominated_rows(F: np.ndarray, CV: np.ndarray, capacity: int) -> np.ndarray:
    """(k,) bool: the rows of ``F (k, m)``, ``CV (k,)`` (k <= 2 ``capacity``) that no other
    dominates, by one program of 2 ``capacity`` rows (the padding infeasible)."""
    pad = 2 * capacity - F.shape[0]
    mask = _nondominated(
        jnp.asarray(np.pad(F, ((0, pad), (0, 0)), mode="edge")),
        jnp.asarray(np.pad(CV, (0, pad), constant_values=np.inf)),
    )
    return np.asarray(mask)[: F.shape[0]]


_nondominated = jax.jit(archive.nondominated_mask)


def _fill_gaps(planning: Planning, spec, X, F, CV, lowest, spread, capacity: int):
    """``(X, F, CV, rays, kept)``: the front ``X, F, CV`` with the polish of as many of its
    gaps' rays (`polish.gap_rays`) as it has room for below ``capacity``, each from the
    member nearest it; ``kept`` of the ``rays`` results join it (feasible at full fidelity,
    moved, and undominated), and the members they dominate leave."""
    members = np.flatnonzero(CV <= 0)
    nearest, directions = polish.gap_rays((F[members] - lowest) / spread, capacity - X.shape[0])
    if not nearest.size:
        return X, F, CV, 0, 0
    starts = X[members[nearest]]
    weights = np.asarray(polish.ray_weights(directions))
    y, f_y, cv_y = _polished(planning, spec, starts, weights, lowest, spread, capacity)
    new = (cv_y <= 0) & np.any(y != starts, axis=1)
    before = X.shape[0]
    keep = _nondominated_rows(np.vstack([F, f_y[new]]), np.concatenate([CV, cv_y[new]]), capacity)
    X, F = np.vstack([X, y[new]])[keep], np.vstack([F, f_y[new]])[keep]
    CV = np.concatenate([CV, cv_y[new]])[keep]
    return X, F, CV, int(nearest.size), int(keep[before:].sum())


def _climbed(planning: Planning, spec, X, F, CV, lowest, spread, capacity: int):
    """``(X, F, CV, before, after)``: the front ``X, F, CV`` (feasible) after its members
    climbed its hypervolume together (`_climb_members`, ``polish_hypervolume_steps``), if
    that raised the hypervolume at full fidelity (objectives normalised by ``lowest`` and
    ``spread``, reference `polish.REFERENCE`), ``before`` and ``after`` it.

    A member's result replaces it if it is feasible at full fidelity; the members then
    re-enter by dominance (`_kept_if_higher`). Like `_polished`, the rows go through programs
    of ``capacity``.
    """
    rows = X.shape[0]
    call = programs(planning)
    nodes, steps = spec.quadrature_nodes, spec.polish_hypervolume_steps
    devices = planning.problem.n_devices
    y = call(
        f"climb {nodes} {steps} {devices}",
        functools.partial(_climb_members, n_nodes=nodes, steps=steps, n_devices=devices),
        _descent(planning),
        _padded(X, capacity),
        lowest,
        spread,
        np.asarray(spec.polish_hypervolume_learning_rate),
        np.asarray(POLISH_SETTINGS["penalty"]),
        np.asarray(rows),
    )
    climbed = _with_exact(call, planning, y, rows)
    return _kept_if_higher((X, F, CV), climbed, lowest, spread, capacity)


def _kept_if_higher(front, climbed, lowest, spread, capacity: int):
    """``(X, F, CV, before, after)``: the ``front`` ``(X, F, CV)`` with each member replaced by
    its row of ``climbed`` ``(y, f_y, cv_y)`` where that is feasible, the dominated members
    then out, if that raises the feasible members' hypervolume (objectives normalised by
    ``lowest`` and ``spread``, reference `polish.REFERENCE`); else ``front`` itself, ``after``
    equal to ``before``."""
    X, F, CV = front
    feasible = climbed[2] <= 0
    X_new, F_new, CV_new = (a.copy() for a in front)
    for old, new in zip((X_new, F_new, CV_new), climbed, strict=True):
        old[feasible] = new[feasible]
    keep = _nondominated_rows(F_new, CV_new, capacity)
    X_new, F_new, CV_new = X_new[keep], F_new[keep], CV_new[keep]
    reference = np.full(F.shape[1], polish.REFERENCE)
    before, after = (
        hypervolume((f[cv <= 0] - lowest) / spread, reference)
        for f, cv in ((F, CV), (F_new, CV_new))
    )
    if after < before:
        return X, F, CV, before, before
    return X_new, F_new, CV_new, before, after


def polish_front(planning: Planning, front: mopso.Result, spec) -> tuple[mopso.Result, dict]:
    """The front after the gradient polish of its feasible members, and of its gaps.

    Each feasible member descends its Chebyshev scalarisation at low fidelity
    (`hexjax.polish`, ``polish_steps`` steps), the result is evaluated at full fidelity and
    replaces the member if it is feasible there and dominates or equals it; the members
    then re-enter by dominance (the dominated ones leave). Then the members climb the
    front's hypervolume together for ``polish_hypervolume_steps`` steps (`_climbed`). With
    ``polish_gap_fill``, as many rays as the repository has room for after that
    (`polish.gap_rays`) are polished from their nearest members as the members were; each
    result feasible at full fidelity joins the front unless a member dominates it (and
    dominated members leave).

    Returns:
      ``(front, summary)``: the polished front (the same arrays' layout as ``front``, at
      most the repository's capacity of rows) and the polish's counts and cost.
    """
    feasible = front.CV <= 0
    if not feasible.any():
        return front, {"members": 0, "accepted": 0, "evaluations_equivalent": 0.0}
    capacity = front.state.repository.valid.shape[0]
    rows = np.flatnonzero(feasible)
    lowest = front.F[rows].min(axis=0)
    spread = np.maximum(front.F[rows].max(axis=0) - lowest, 1e-12)
    own = np.asarray(
        jax.vmap(polish.chebyshev_weights, (0, None, None))(front.F[rows], lowest, spread)
    )
    y, f_y, cv_y = _polished(planning, spec, front.X[rows], own, lowest, spread, capacity)
    accepted = (cv_y <= 0) & np.all(f_y <= front.F[rows], axis=1)
    X, F, CV = front.X.copy(), front.F.copy(), front.CV.copy()
    X[rows[accepted]], F[rows[accepted]], CV[rows[accepted]] = (
        y[accepted],
        f_y[accepted],
        cv_y[accepted],
    )
    keep = _nondominated_rows(F, CV, capacity)
    X, F, CV = X[keep], F[keep], CV[keep]
    steps, climb_steps, climbers = spec.polish_steps, spec.polish_hypervolume_steps, X.shape[0]
    summary = {"members": int(rows.size), "accepted": int(accepted.sum()), "steps": steps}
    cost = _polish_cost(rows.size, steps, GRADIENT_EVALUATIONS)
    if climb_steps:
        X, F, CV, before, after = _climbed(planning, spec, X, F, CV, lowest, spread, capacity)
        summary["hypervolume"] = {"before": before, "after": after, "members": climbers}
        cost += _polish_cost(climbers, climb_steps, CLIMB_EVALUATIONS)
    rays, gap_members = 0, 0
    if spec.polish_gap_fill:
        X, F, CV, rays, gap_members = _fill_gaps(planning, spec, X, F, CV, lowest, spread, capacity)
        cost += _polish_cost(rays, steps, GRADIENT_EVALUATIONS)
    summary.update(gap_rays=rays, gap_members=gap_members, evaluations_equivalent=cost)
    return front._replace(X=X, F=F, CV=CV), summary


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
      The fronts of ``plannings`` (at the search's fidelity), in order.
    """
    count, size = len(plannings), batch_problems(spec)
    if not 1 <= count <= size:
        raise ValueError(f"{count} problems: between 1 and batch_problems {size}")
    if len({p.key for p in plannings}) != 1:
        raise ValueError("the problems of a batch must be of one kind (the same Planning.key)")
    problems = jax.tree.map(lambda *a: jnp.stack(a), *[p.problem for p in plannings])
    keys = jnp.stack([jax.random.key_data(jax.random.key(s)) for s in seeds])
    fronts = mopso.run_batch(
        sharding.pad(problems, size),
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
    return fronts[:count]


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


def _save_checkpoint(path: Path, state: mopso.State, seed: int) -> None:
    partial = path.with_suffix(".partial.npz")
    np.savez(partial, seed=seed, **mopso.state_arrays(state))
    partial.replace(path)  # atomic: an interrupted save leaves the last checkpoint intact


def _load_checkpoint(path: Path) -> tuple[mopso.State, int]:
    with np.load(path) as arrays:
        return mopso.state_from_arrays(arrays), int(arrays["seed"])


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
      seed: PRNG seed; with ``resume`` the checkpoint's seed is used.
      resume: continue from ``out/checkpoint.npz`` (from the start if the run was stopped
        before its first checkpoint).
      progress: called as ``progress(iterations_done, n_iterations)`` after each chunk of
        ``checkpoint_every`` iterations, once the checkpoint is written.

    Returns:
      The `Plan`.
    """
    started = time.perf_counter()
    out = Path(out)
    spec = config.planner
    planning = planning_problem(config)
    state = None
    if resume and (out / CHECKPOINT).exists():
        state, seed = _load_checkpoint(out / CHECKPOINT)

    def on_chunk(done: int, state: mopso.State) -> None:
        _save_checkpoint(out / CHECKPOINT, state, seed)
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
    summary = {"search": spec.fidelity}
    if spec.fidelity == "low":
        error = np.abs(search.F - front.F) / np.abs(front.F)
        summary |= {
            "quadrature_nodes": spec.quadrature_nodes,
            "largest_relative_error": dict(
                zip(OBJECTIVE_NAMES, error.max(axis=0).tolist(), strict=True)
            ),
            "infeasible_at_full": np.flatnonzero((search.CV <= 0) & (front.CV > 0)).tolist(),
        }
    return summary
