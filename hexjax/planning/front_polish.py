"""The gradient polish of planning problems' fronts (SPEC §8.2), for `hexjax.planning.plan`.

`polish_fronts` runs `hexjax.moo.polish` on the hexapod: each feasible member descends its own
Chebyshev scalarisation at low fidelity, then (``polish_hypervolume_steps``) the members
climb the front's hypervolume together, then (``polish_gap_fill``) the rays the front leaves
uncovered are polished from their nearest members; every result is evaluated at full
fidelity before it may replace or join a member. It polishes a batch of problems at once:
each stage is one compiled program over the batch's lanes
(`hexjax.planning.search.padded_lanes`), vmapped, of the repository's capacity a lane,
called through `hexjax.planning.search.programs`; which members go in and which stay is
each problem's own, on the host.
"""

import functools
from collections.abc import Callable, Mapping, Sequence
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hexjax.mechanism.dynamics import Model
from hexjax.moo import archive, mopso, polish
from hexjax.moo.indicators import hypervolumes, least_and_range
from hexjax.planning import candidate
from hexjax.planning.search import Planning, exact_rows, lanes_of, programs
from hexjax.planning.settings import PlannerSettings, polish_batch
from hexjax.planning.trajectory import Margins, MotionLimits
from hexjax.runtime import sharding

__all__ = ["POLISH_REQUIRED", "POLISH_SETTINGS", "polish_fronts"]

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
# evaluation of a result (as `hexjax.planning.search.exact_fronts` runs it: 21.0–33.7, median 27.4).
GRADIENT_EVALUATIONS = 5.5
CLIMB_EVALUATIONS = 6.7
FULL_EVALUATIONS = 27.4


def _polish_cost(members: int, steps: int, per_step: float) -> float:
    """Evaluations-equivalent of ``members`` rows descended ``steps`` steps of ``per_step``
    evaluations each, then each evaluated at full fidelity."""
    return members * (steps * per_step + FULL_EVALUATIONS)


class _Descent(NamedTuple):
    """What the polish's descents evaluate a candidate with, a pytree of arrays (with a
    leading axis L, one lane a problem, where `_descent` builds it)."""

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


def _descent(lanes: Planning) -> _Descent:
    """The `_Descent` of every lane of ``lanes``."""
    n_lanes = lanes.start.shape[0]
    bounds = (lanes.problem.lower, lanes.problem.upper)
    required = jax.tree.map(lambda least: np.full(n_lanes, least), POLISH_REQUIRED)
    return _Descent(lanes.model, lanes.limits, lanes.start, lanes.end, *bounds, required)


@functools.partial(jax.jit, static_argnames=("n_nodes", "steps", "batch_size", "n_devices"))
def _polish_lanes(
    descent, x, weights, lowest, spread, settings, count, *, n_nodes, steps, batch_size, n_devices
):
    """The first ``count (L,)`` rows of each lane's ``x (L, k, d)`` polished along their
    ``weights (L, k, m)``, ``batch_size`` at a time on each of ``n_devices``; see
    `hexjax.moo.polish`."""

    def one(descent, x, weights, lowest, spread, count):
        return polish.polish(
            descent.evaluation(n_nodes),
            *(x, weights, descent.lower, descent.upper, lowest, spread, settings, steps),
            count=count,
            batch_size=batch_size,
            n_devices=n_devices,
        )

    return jax.vmap(one)(descent, x, weights, lowest, spread, count)


@functools.partial(jax.jit, static_argnames=("n_nodes", "steps", "n_devices"))
def _climb_lanes(
    descent, x, lowest, spread, learning_rate, penalty, count, *, n_nodes, steps, n_devices
):
    """The first ``count (L,)`` rows of each lane's ``x (L, k, d)`` moved together up their
    hypervolume (objectives normalised by ``lowest`` and ``spread``, (L, m)) on
    ``n_devices``; see `polish.ascend_hypervolume`."""

    def one(descent, x, lowest, spread, count):
        return polish.ascend_hypervolume(
            descent.evaluation(n_nodes),
            *(x, descent.lower, descent.upper, lowest, spread, learning_rate, penalty, steps),
            count=count,
            n_devices=n_devices,
        )

    return jax.vmap(one)(descent, x, lowest, spread, count)


def _padded(a: np.ndarray, rows: int) -> np.ndarray:
    """``a`` with its last row repeated to ``rows`` rows."""
    return np.concatenate([a, np.repeat(a[-1:], rows - a.shape[0], axis=0)])


def _rows_in_lanes(rows: Mapping[int, np.ndarray], n_lanes: int, capacity: int):
    """``(x (L, capacity, …), count (L,))``: each problem's rows padded to ``capacity`` at its
    lane (`lanes_of`), and how many are its own (0 in the other lanes)."""
    x = lanes_of({i: _padded(a, capacity) for i, a in rows.items()}, n_lanes)
    count = np.array([len(rows[i]) if i in rows else 0 for i in range(n_lanes)])
    return x, count


def _norms_in_lanes(norms: Mapping[int, tuple], n_lanes: int) -> tuple[np.ndarray, np.ndarray]:
    """``(lowest (L, m), spread (L, m))`` of each problem's normalisation, at its lane."""
    return tuple(lanes_of({i: n[part] for i, n in norms.items()}, n_lanes) for part in (0, 1))


def _with_exact(lanes: Planning, y, count: np.ndarray, problems) -> dict[int, tuple]:
    """Problem -> ``(y, f, cv)``: the first ``count`` rows of its lane of ``y (L, capacity,
    d)``, with their objectives and violations at full fidelity (`exact_rows`, the other
    rows skipped), for each of ``problems``."""
    y = sharding.fetch(y)
    active = np.arange(y.shape[1])[None] < count[:, None]
    points = sharding.fetch(exact_rows(lanes, y, active))
    return {
        i: (y[i, : count[i]], points.f[i, : count[i]], points.cv[i, : count[i]]) for i in problems
    }


def _polished(
    lanes: Planning,
    settings: PlannerSettings,
    starts: Mapping[int, np.ndarray],
    weights: np.ndarray,
    norms: Mapping[int, tuple],
    capacity: int,
) -> dict[int, tuple]:
    """Problem -> ``(y, f, cv)``: the rows of its ``starts (k, d)`` each polished along its
    row of its lane of ``weights (L, capacity, m)`` (`_polish_lanes`, objectives normalised
    by its ``norms``: lowest and spread), at full fidelity.

    The problems' rows go through the programs together, each lane padded to ``capacity``
    (the repository's), so that every polish runs the same two programs. The polish deals
    each lane's rows out over the devices the search evaluates on, each descending
    `polish_batch` rows at a time up to the batch holding the last row of the lane with the
    most (vmapped, every lane computes as many: placeholder lanes too); the evaluation at
    full fidelity costs what the rows need, not L × ``capacity``.
    """
    n_lanes = lanes.start.shape[0]
    x, count = _rows_in_lanes(starts, n_lanes, capacity)
    descent_settings = polish.Settings(settings.polish_learning_rate, **POLISH_SETTINGS)
    steps, nodes, batch = settings.polish_steps, settings.quadrature_nodes, polish_batch(settings)
    devices = lanes.problem.n_devices  # as the search evaluates
    y, _ = programs(lanes)(
        f"polish lanes {nodes} {steps} {batch} {devices}",
        functools.partial(
            _polish_lanes, n_nodes=nodes, steps=steps, batch_size=batch, n_devices=devices
        ),
        _descent(lanes),
        x,
        weights,
        *_norms_in_lanes(norms, n_lanes),
        descent_settings,
        count,
    )
    return _with_exact(lanes, y, count, starts)


_nondominated_lanes = jax.jit(jax.vmap(archive.nondominated_mask))


def _nondominated_rows(fronts: Mapping[int, tuple], n_lanes: int, capacity: int) -> dict:
    """Problem -> (k,) bool: the rows of its ``(F (k, m), CV (k,))`` (k <= 2 ``capacity``)
    that no other dominates, by one program of 2 ``capacity`` rows a lane (the padding
    infeasible)."""
    rows = 2 * capacity
    padded = {
        i: (_padded(F, rows), np.pad(CV, (0, rows - len(CV)), constant_values=np.inf))
        for i, (F, CV) in fronts.items()
    }
    F, CV = (lanes_of({i: p[part] for i, p in padded.items()}, n_lanes) for part in (0, 1))
    mask = np.asarray(_nondominated_lanes(jnp.asarray(F), jnp.asarray(CV)))
    return {i: mask[i, : fronts[i][0].shape[0]] for i in fronts}


def _fill_gaps(
    lanes: Planning,
    settings: PlannerSettings,
    fronts: Mapping[int, tuple],
    capacity: int,
) -> dict[int, tuple]:
    """Problem -> ``(X, F, CV, rays, kept)``: its front ``(X, F, CV)`` with the polish of as
    many of its gaps' rays (`polish.gap_rays`) as it has room for below ``capacity``, each
    from the member nearest it; ``kept`` of the ``rays`` results join it (feasible at full
    fidelity, moved, and undominated), and the members they dominate leave.

    A front's gaps are those of the front as it is, normalised by its own range (the polish
    moved members below the lowest values it started from, and below z* a member's ray is
    lost); the rays of every problem are polished together (`_polished`).
    """
    n_lanes = lanes.start.shape[0]
    filled = {i: (*front, 0, 0) for i, front in fronts.items()}
    starts, directions, norms = {}, {}, {}
    for i, (X, F, CV) in fronts.items():
        members = np.flatnonzero(CV <= 0)
        lowest, spread = least_and_range(F[members])
        nearest, rays = polish.gap_rays((F[members] - lowest) / spread, capacity - len(X))
        if nearest.size:
            starts[i], directions[i], norms[i] = X[members[nearest]], rays, (lowest, spread)
    if not starts:
        return filled
    weights = np.asarray(polish.ray_weights(_rows_in_lanes(directions, n_lanes, capacity)[0]))
    polished = _polished(lanes, settings, starts, weights, norms, capacity)
    joined = {}
    for i, (y, f_y, cv_y) in polished.items():
        X, F, CV = fronts[i]
        new = (cv_y <= 0) & np.any(y != starts[i], axis=1)
        joined[i] = (
            np.vstack([X, y[new]]),
            np.vstack([F, f_y[new]]),
            np.concatenate([CV, cv_y[new]]),
        )
    keep = _nondominated_rows({i: (F, CV) for i, (_, F, CV) in joined.items()}, n_lanes, capacity)
    for i, (X, F, CV) in joined.items():
        before = fronts[i][0].shape[0]
        filled[i] = (
            X[keep[i]],
            F[keep[i]],
            CV[keep[i]],
            len(starts[i]),
            int(keep[i][before:].sum()),
        )
    return filled


def _climbed(
    lanes: Planning,
    settings: PlannerSettings,
    fronts: Mapping[int, tuple],
    norms: Mapping[int, tuple],
    capacity: int,
) -> dict[int, tuple]:
    """Problem -> ``(X, F, CV, before, after)``: its front ``(X, F, CV)`` (feasible) after its
    members climbed its hypervolume together (`_climb_lanes`, ``polish_hypervolume_steps``), if
    that raised the hypervolume at full fidelity (objectives normalised by its ``norms``,
    reference `polish.REFERENCE`), ``before`` and ``after`` it.

    A member's result replaces it if it is feasible at full fidelity; the members then
    re-enter by dominance (`_kept_if_higher`). Like `_polished`, every problem's rows go
    through the programs together, a lane of ``capacity`` rows each.
    """
    n_lanes = lanes.start.shape[0]
    x, count = _rows_in_lanes({i: front[0] for i, front in fronts.items()}, n_lanes, capacity)
    nodes, steps = settings.quadrature_nodes, settings.polish_hypervolume_steps
    devices = lanes.problem.n_devices
    y = programs(lanes)(
        f"climb lanes {nodes} {steps} {devices}",
        functools.partial(_climb_lanes, n_nodes=nodes, steps=steps, n_devices=devices),
        _descent(lanes),
        x,
        *_norms_in_lanes(norms, n_lanes),
        np.asarray(settings.polish_hypervolume_learning_rate),
        np.asarray(POLISH_SETTINGS["penalty"]),
        count,
    )
    climbed = _with_exact(lanes, y, count, fronts)
    return _kept_if_higher(fronts, climbed, norms, n_lanes, capacity)


def _kept_if_higher(fronts, climbed, norms, n_lanes: int, capacity: int) -> dict[int, tuple]:
    """Problem -> ``(X, F, CV, before, after)``: its front ``(X, F, CV)`` with each member
    replaced by its row of ``climbed`` ``(y, f_y, cv_y)`` where that is feasible, the
    dominated members then out (`_nondominated_rows`, every problem at once), if that raises
    the feasible members' hypervolume (objectives normalised by its ``norms``: lowest and
    spread; reference `polish.REFERENCE`); else its front itself, ``after`` equal to
    ``before``."""
    replaced = {}
    for i, front in fronts.items():
        feasible = climbed[i][2] <= 0
        replaced[i] = tuple(a.copy() for a in front)
        for old, new in zip(replaced[i], climbed[i], strict=True):
            old[feasible] = new[feasible]
    keep = _nondominated_rows({i: (F, CV) for i, (_, F, CV) in replaced.items()}, n_lanes, capacity)
    replaced = {i: tuple(a[keep[i]] for a in front) for i, front in replaced.items()}
    feasible = [
        (f[cv <= 0] - norms[i][0]) / norms[i][1]
        for i in fronts
        for _, f, cv in (fronts[i], replaced[i])
    ]
    reference = np.full(feasible[0].shape[1], polish.REFERENCE)
    volumes = hypervolumes(feasible, reference, capacity).reshape(-1, 2).tolist()
    kept = {}
    for (i, front), (before, after) in zip(fronts.items(), volumes, strict=True):
        kept[i] = (*replaced[i], before, after) if after >= before else (*front, before, before)
    return kept


def polish_fronts(
    lanes: Planning, fronts: Sequence[mopso.Result], settings: PlannerSettings
) -> tuple[list[mopso.Result], list[dict]]:
    """The fronts of P problems after the gradient polish of their feasible members, and of
    their gaps.

    Each feasible member descends its Chebyshev scalarisation at low fidelity
    (`hexjax.moo.polish`, ``polish_steps`` steps), the result is evaluated at full fidelity and
    replaces the member if it is feasible there and dominates or equals it; the members
    then re-enter by dominance (the dominated ones leave). Then the members climb the
    front's hypervolume together for ``polish_hypervolume_steps`` steps (`_climbed`). With
    ``polish_gap_fill``, as many rays as the repository has room for after that
    (`polish.gap_rays`) are polished from their nearest members as the members were; each
    result feasible at full fidelity joins the front unless a member dominates it (and
    dominated members leave). Each stage runs every problem that takes part in it in one
    program over the lanes; a problem's result is the one it gets alone.

    Args:
      lanes: the problems as lanes (`hexjax.planning.search.padded_lanes`), problem i at lane i.
      fronts: the P problems' fronts at full fidelity.
      settings: the planner's (the polish's steps, rates, batch and the gap fill).

    Returns:
      ``(fronts, summaries)``, one a problem: the polished front (the same arrays' layout as
      its front, at most the repository's capacity of rows) and the polish's counts and cost.
    """
    summaries = [{"members": 0, "accepted": 0, "evaluations_equivalent": 0.0} for _ in fronts]
    members = {i: np.flatnonzero(front.CV <= 0) for i, front in enumerate(fronts)}
    members = {i: rows for i, rows in members.items() if rows.size}
    if not members:
        return list(fronts), summaries
    n_lanes, capacity = lanes.start.shape[0], fronts[0].state.repository.valid.shape[0]
    norms = {i: least_and_range(fronts[i].F[rows]) for i, rows in members.items()}
    objectives, _ = _rows_in_lanes(
        {i: fronts[i].F[rows] for i, rows in members.items()}, n_lanes, capacity
    )
    lowest, spread = (a[:, None] for a in _norms_in_lanes(norms, n_lanes))
    own = np.asarray(polish.chebyshev_weights(objectives, lowest, spread))
    starts = {i: fronts[i].X[rows] for i, rows in members.items()}
    polished = _polished(lanes, settings, starts, own, norms, capacity)
    steps, climb_steps = settings.polish_steps, settings.polish_hypervolume_steps
    current, costs = {}, {}
    for i, rows in members.items():
        y, f_y, cv_y = polished[i]
        front = fronts[i]
        accepted = (cv_y <= 0) & np.all(f_y <= front.F[rows], axis=1)
        X, F, CV = front.X.copy(), front.F.copy(), front.CV.copy()
        X[rows[accepted]], F[rows[accepted]], CV[rows[accepted]] = (
            y[accepted],
            f_y[accepted],
            cv_y[accepted],
        )
        current[i] = (X, F, CV)
        summaries[i] = {"members": int(rows.size), "accepted": int(accepted.sum()), "steps": steps}
        costs[i] = _polish_cost(rows.size, steps, GRADIENT_EVALUATIONS)
    keep = _nondominated_rows({i: (F, CV) for i, (_, F, CV) in current.items()}, n_lanes, capacity)
    current = {i: tuple(a[keep[i]] for a in front) for i, front in current.items()}
    if climb_steps:
        climbers = {i: len(front[0]) for i, front in current.items()}
        climbed = _climbed(lanes, settings, current, norms, capacity)
        for i, (X, F, CV, before, after) in climbed.items():
            current[i] = (X, F, CV)
            summaries[i]["hypervolume"] = {"before": before, "after": after, "members": climbers[i]}
            costs[i] += _polish_cost(climbers[i], climb_steps, CLIMB_EVALUATIONS)
    filled = {i: (*front, 0, 0) for i, front in current.items()}
    if settings.polish_gap_fill:
        filled = _fill_gaps(lanes, settings, current, capacity)
    results = list(fronts)
    for i, (X, F, CV, rays, gap_members) in filled.items():
        cost = costs[i] + _polish_cost(rays, steps, GRADIENT_EVALUATIONS)
        summaries[i].update(gap_rays=rays, gap_members=gap_members, evaluations_equivalent=cost)
        results[i] = fronts[i]._replace(X=X, F=F, CV=CV)
    return results, summaries
