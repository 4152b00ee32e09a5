"""The pick of a planning front (SPEC §5, thesis Chapter 5.1): the "average best" member,
re-sampled every ``check_step`` (1 ms) and re-checked against every constraint.

`choose` takes the average best feasible member (equal weights on objectives normalised
over them, or the settings' weights) whose re-check holds, the next best if it fails;
`choose_polished` the pick of a polished front that is never worse than the unpolished pick.
"""

import functools
from typing import NamedTuple

import jax
import numpy as np

from hexjax.mechanism.motion import Motion
from hexjax.moo import mopso
from hexjax.moo.indicators import least_and_range
from hexjax.planning import trajectory
from hexjax.planning.search import Planning, programs
from hexjax.planning.settings import check_samples
from hexjax.planning.trajectory import Margins

__all__ = ["Pick", "choose", "choose_polished", "pick_index", "pick_order", "recheck"]


class Pick(NamedTuple):
    """The chosen repository member, re-sampled every ``check_step`` and re-checked.

    Attributes:
      index: its row in the repository (and in ``pareto.csv``).
      decision: (36,) its decision vector.
      motion: the `Motion` at the re-check samples, numpy.
      objectives: (3,) objectives recomputed from those samples.
      margins: per-sample `Margins` at those samples, numpy.
    """

    index: int
    decision: np.ndarray
    motion: Motion
    objectives: np.ndarray
    margins: Margins

    @property
    def min_margins(self) -> dict[str, float]:
        """Least margin of each constraint over the samples (> 0: it holds throughout)."""
        return trajectory.least_margins(self.margins)

    @property
    def feasible(self) -> bool:
        """Whether every constraint holds at every re-check sample."""
        return all(m > 0 for m in self.min_margins.values())


def pick_order(objectives: np.ndarray, weights) -> np.ndarray:
    """Rows from the "average best" member on: weighted sums of min-max normalised objectives,
    ascending (ties in row order); an objective constant up to round-off counts for nothing
    (`hexjax.moo.indicators.least_and_range`).

    Args:
      objectives: (k, m) objectives of the repository, k >= 1.
      weights: (m,) non-negative weights (the thesis: equal).

    Returns:
      (k,) row indices.
    """
    lowest, spread = least_and_range(objectives)
    return np.argsort(((objectives - lowest) / spread) @ np.asarray(weights, float), stable=True)


def pick_index(objectives: np.ndarray, weights) -> int:
    """Row of the "average best" member: the first of `pick_order`."""
    return int(pick_order(objectives, weights)[0])


@functools.partial(jax.jit, static_argnames="capacity")
def _recheck(model, limits, start, end, decision, n_samples, capacity):
    spline = trajectory.decode(decision, start, end)
    motion = trajectory.motion_at(
        model, spline, trajectory.padded_times(spline, n_samples, capacity)
    )
    length = limits.pose.characteristic_length
    objectives = trajectory.objectives(motion, length, n_samples)
    return motion, objectives, trajectory.margins(model, limits, motion)


def recheck(
    planning: Planning, decision: np.ndarray, step: float, capacity: int
) -> tuple[Motion, np.ndarray, Margins]:
    """A decision's motion sampled at most ``step`` apart, its objectives and margins (numpy).

    The samples are ``ceil(t_6 / step) + 1`` instants evenly spread over ``[0, t_6]``,
    computed in one program of ``capacity`` samples (`hexjax.planning.settings.check_capacity`)
    for every duration.
    """
    duration = float(np.sum(decision[-trajectory.N_INTERVALS :]))
    n_samples = check_samples(duration, step)
    if n_samples > capacity:
        raise ValueError(f"a {duration:g} s motion needs {n_samples} > {capacity} samples")
    motion, objectives, margins = programs(planning)(
        f"recheck {capacity}",
        functools.partial(_recheck, capacity=capacity),
        planning.model,
        planning.limits,
        planning.start,
        planning.end,
        decision,
        n_samples,
    )
    counted = functools.partial(jax.tree.map, lambda a: np.asarray(a)[:n_samples])
    return counted(motion), np.asarray(objectives), counted(margins)


def choose(
    planning: Planning, front: mopso.Result, weights, step: float, capacity: int
) -> tuple[Pick, list[int]]:
    """The pick: the "average best" feasible member that passes its re-check at ``step``.

    Members feasible at full fidelity are re-checked in `pick_order` (normalised over them)
    until one holds at every re-check sample; with none feasible, the average best of all.

    Returns:
      ``(pick, rejected)``: the `Pick` (infeasible when no candidate passed: the first one
      tried) and the rows whose re-check failed before it, in order.
    """
    feasible = np.flatnonzero(front.CV <= 0)
    rows = feasible if feasible.size else np.arange(front.F.shape[0])
    candidates = rows[pick_order(front.F[rows], weights)]
    if not feasible.size:
        candidates = candidates[:1]
    rejected, first = [], None
    for index in candidates.tolist():
        pick = Pick(index, front.X[index], *recheck(planning, front.X[index], step, capacity))
        if pick.feasible:
            return pick, rejected
        rejected.append(index)
        first = pick if first is None else first
    return first, rejected


def choose_polished(
    planning: Planning,
    front: mopso.Result,
    unpolished: Pick,
    unpolished_f: np.ndarray,
    weights,
    step: float,
    capacity: int,
) -> tuple[Pick, list[int], mopso.Result]:
    """The pick of the polished front, never worse than the unpolished pick at 1 kHz.

    The feasible members whose objectives dominate or equal the unpolished pick's
    (``unpolished_f``, full fidelity) are re-checked in `pick_order`; the first that is
    feasible at the re-check with objectives there dominating or equal to the unpolished
    pick's wins. With none, the unpolished pick stays (its row appended to ``front`` if the
    polish replaced it).

    Returns:
      ``(pick, rejected, front)``: as `choose`, and the front, of which ``pick.index`` is a
      row.
    """
    better = np.flatnonzero((front.CV <= 0) & np.all(front.F <= unpolished_f, axis=1))
    rejected = []
    for index in better[pick_order(front.F[better], weights)].tolist() if better.size else []:
        pick = Pick(index, front.X[index], *recheck(planning, front.X[index], step, capacity))
        if pick.feasible and np.all(pick.objectives <= unpolished.objectives):
            return pick, rejected, front
        rejected.append(index)
    same = np.flatnonzero(np.all(front.X == unpolished.decision, axis=1))
    if not same.size:
        front = front._replace(
            X=np.vstack([front.X, unpolished.decision]),
            F=np.vstack([front.F, unpolished_f]),
            CV=np.append(front.CV, 0.0),
        )
        same = [front.X.shape[0] - 1]
    return unpolished._replace(index=int(same[0])), rejected, front
