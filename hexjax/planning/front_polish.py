"""The gradient polish of a planning problem's front (SPEC §8.2), for `hexjax.planning.plan`.

`polish_front` runs `hexjax.moo.polish` on the hexapod: each feasible member descends its own
Chebyshev scalarisation at low fidelity, then (``polish_hypervolume_steps``) the members
climb the front's hypervolume together, then (``polish_gap_fill``) the rays the front leaves
uncovered are polished from their nearest members; every result is evaluated at full
fidelity before it may replace or join a member. Each descent is one compiled program of the
repository's capacity, called through `hexjax.planning.search.programs`.
"""

import functools
from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import ArrayLike

from hexjax.mechanism.dynamics import Model
from hexjax.moo import archive, mopso, polish
from hexjax.moo.indicators import hypervolume, least_and_range
from hexjax.planning import candidate
from hexjax.planning.search import Planning, evaluate_rows, programs
from hexjax.planning.settings import PlannerSettings, polish_batch
from hexjax.planning.trajectory import Margins, MotionLimits

__all__ = ["POLISH_REQUIRED", "POLISH_SETTINGS", "polish_front"]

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
# evaluation of a result (as `hexjax.planning.search.exact_front` runs it: 21.0–33.7, median 27.4).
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
        """``y (d,) -> (f (m,), cv ())`` at low fidelity (`candidate.evaluate_quadrature`)."""
        return functools.partial(
            candidate.evaluate_quadrature,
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
    ``batch_size`` at a time on each of ``n_devices``; see `hexjax.moo.polish`."""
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


def _with_exact(call: Callable, planning: Planning, y: ArrayLike, rows: int) -> tuple:
    """``(y, f, cv)`` of the first ``rows`` rows of ``y (capacity, d)``, their objectives and
    violations at full fidelity (the ``exact`` program, the other rows skipped)."""
    points = call("exact", evaluate_rows, planning.exact, y, np.arange(y.shape[0]) < rows)
    return tuple(np.asarray(a)[:rows] for a in (y, points.f, points.cv))


def _padded(a: np.ndarray, rows: int) -> np.ndarray:
    """``a`` with its last row repeated to ``rows`` rows."""
    return np.concatenate([a, np.repeat(a[-1:], rows - a.shape[0], axis=0)])


def _polished(
    planning: Planning, settings: PlannerSettings, x, weights, lowest, spread, capacity: int
):
    """``(y, f, cv)``: the rows of ``x (k, d)`` each polished along its ``weights (k, m)``
    (`_polish_members`, objectives normalised by ``lowest`` and ``spread``), at full fidelity.

    The rows go through the programs padded to ``capacity`` (the repository's), so that
    every polish of a planning problem runs the same two programs; both cost what the ``k``
    rows need, not ``capacity``. The polish deals them out over the devices the search
    evaluates on, each descending `polish_batch` rows at a time.
    """
    rows = x.shape[0]
    descent_settings = polish.Settings(settings.polish_learning_rate, **POLISH_SETTINGS)
    steps, nodes, batch = settings.polish_steps, settings.quadrature_nodes, polish_batch(settings)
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
        descent_settings,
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


def _fill_gaps(
    planning: Planning, settings: PlannerSettings, X, F, CV, lowest, spread, capacity: int
):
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
    y, f_y, cv_y = _polished(planning, settings, starts, weights, lowest, spread, capacity)
    new = (cv_y <= 0) & np.any(y != starts, axis=1)
    before = X.shape[0]
    keep = _nondominated_rows(np.vstack([F, f_y[new]]), np.concatenate([CV, cv_y[new]]), capacity)
    X, F = np.vstack([X, y[new]])[keep], np.vstack([F, f_y[new]])[keep]
    CV = np.concatenate([CV, cv_y[new]])[keep]
    return X, F, CV, int(nearest.size), int(keep[before:].sum())


def _climbed(
    planning: Planning, settings: PlannerSettings, X, F, CV, lowest, spread, capacity: int
):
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
    nodes, steps = settings.quadrature_nodes, settings.polish_hypervolume_steps
    devices = planning.problem.n_devices
    y = call(
        f"climb {nodes} {steps} {devices}",
        functools.partial(_climb_members, n_nodes=nodes, steps=steps, n_devices=devices),
        _descent(planning),
        _padded(X, capacity),
        lowest,
        spread,
        np.asarray(settings.polish_hypervolume_learning_rate),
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


def polish_front(
    planning: Planning, front: mopso.Result, settings: PlannerSettings
) -> tuple[mopso.Result, dict]:
    """The front after the gradient polish of its feasible members, and of its gaps.

    Each feasible member descends its Chebyshev scalarisation at low fidelity
    (`hexjax.moo.polish`, ``polish_steps`` steps), the result is evaluated at full fidelity and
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
    lowest, spread = least_and_range(front.F[rows])
    own = np.asarray(
        jax.vmap(polish.chebyshev_weights, (0, None, None))(front.F[rows], lowest, spread)
    )
    y, f_y, cv_y = _polished(planning, settings, front.X[rows], own, lowest, spread, capacity)
    accepted = (cv_y <= 0) & np.all(f_y <= front.F[rows], axis=1)
    X, F, CV = front.X.copy(), front.F.copy(), front.CV.copy()
    X[rows[accepted]], F[rows[accepted]], CV[rows[accepted]] = (
        y[accepted],
        f_y[accepted],
        cv_y[accepted],
    )
    keep = _nondominated_rows(F, CV, capacity)
    X, F, CV = X[keep], F[keep], CV[keep]
    steps, climb_steps = settings.polish_steps, settings.polish_hypervolume_steps
    climbers = X.shape[0]
    summary = {"members": int(rows.size), "accepted": int(accepted.sum()), "steps": steps}
    cost = _polish_cost(rows.size, steps, GRADIENT_EVALUATIONS)
    if climb_steps:
        X, F, CV, before, after = _climbed(planning, settings, X, F, CV, lowest, spread, capacity)
        summary["hypervolume"] = {"before": before, "after": after, "members": climbers}
        cost += _polish_cost(climbers, climb_steps, CLIMB_EVALUATIONS)
    rays, gap_members = 0, 0
    if settings.polish_gap_fill:
        # The gaps of the front as it is now, normalised by its own range: the polish moved
        # members below the lowest values it started from, and below z* a member's ray is lost.
        now = least_and_range(F[CV <= 0])
        X, F, CV, rays, gap_members = _fill_gaps(planning, settings, X, F, CV, *now, capacity)
        cost += _polish_cost(rays, steps, GRADIENT_EVALUATIONS)
    summary.update(gap_rays=rays, gap_members=gap_members, evaluations_equivalent=cost)
    return front._replace(X=X, F=F, CV=CV), summary
