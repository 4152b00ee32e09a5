"""The pick of a planning front (SPEC §5, thesis Chapter 5.1): the "average best" member,
re-sampled every ``check_step`` (1 ms) and re-checked against every constraint.

`choose` takes the average best feasible member (equal weights on objectives normalised
over them, or the settings' weights) whose re-check holds, the next best if it fails;
`choose_polished` the pick of a polished front that is never worse than the unpolished pick.
Both pick for a batch of problems at once: each round re-checks one candidate of every
problem still without a pick in one program over the batch's lanes (`recheck`).
"""

import functools
from collections.abc import Callable, Mapping, Sequence
from typing import NamedTuple

import jax
import numpy as np

from hexjax.mechanism.motion import Motion
from hexjax.moo import mopso
from hexjax.moo.indicators import least_and_range
from hexjax.planning import trajectory
from hexjax.planning.search import Planning, lanes_of, programs
from hexjax.planning.settings import check_samples
from hexjax.planning.trajectory import Margins
from hexjax.runtime import sharding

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


def _recheck_one(model, limits, start, end, decision, n_samples, capacity):
    """A decision's motion at ``n_samples`` instants (padded to ``capacity``), its objectives
    and margins."""
    spline = trajectory.decode(decision, start, end)
    motion = trajectory.motion_at(
        model, spline, trajectory.padded_times(spline, n_samples, capacity)
    )
    length = limits.pose.characteristic_length
    objectives = trajectory.objectives(motion, length, n_samples)
    return motion, objectives, trajectory.margins(model, limits, motion)


@functools.partial(jax.jit, static_argnames="capacity")
def _recheck_lanes(model, limits, start, end, decision, n_samples, capacity):
    """`_recheck_one` of every lane (leading axis L on every argument)."""
    return jax.vmap(functools.partial(_recheck_one, capacity=capacity))(
        model, limits, start, end, decision, n_samples
    )


def recheck(
    lanes: Planning, decisions: Mapping[int, np.ndarray], step: float, capacity: int
) -> dict[int, tuple[Motion, np.ndarray, Margins]]:
    """Some problems' decisions, each at its lane of ``lanes``, re-checked together: each one's
    motion sampled at most ``step`` apart, its objectives and margins (numpy).

    A decision's samples are ``ceil(t_6 / step) + 1`` instants evenly spread over
    ``[0, t_6]``, computed in one program of ``capacity`` samples a lane
    (`hexjax.planning.settings.check_capacity`) for every duration and every lane.

    Args:
      lanes: the problems as lanes (`hexjax.planning.search.padded_lanes`).
      decisions: problem (lane) index -> its (36,) decision; the other lanes compute a copy,
        dropped.
      step: s, the re-check's largest step.
      capacity: samples a lane.

    Returns:
      Problem index -> ``(motion, objectives (3,), margins)`` at its samples.

    Raises:
      ValueError: a motion needs more than ``capacity`` samples.
    """
    n_samples = {}
    for i, decision in decisions.items():
        duration = float(np.sum(decision[-trajectory.N_INTERVALS :]))
        n_samples[i] = check_samples(duration, step)
        if n_samples[i] > capacity:
            raise ValueError(f"a {duration:g} s motion needs {n_samples[i]} > {capacity} samples")
    n_lanes = lanes.start.shape[0]
    motion, objectives, margins = sharding.fetch(
        programs(lanes)(
            f"recheck lanes {capacity}",
            functools.partial(_recheck_lanes, capacity=capacity),
            lanes.model,
            lanes.limits,
            lanes.start,
            lanes.end,
            lanes_of(decisions, n_lanes),
            lanes_of(n_samples, n_lanes),
        )
    )

    def counted(tree, lane: int, n: int):
        return jax.tree.map(lambda a: a[lane, :n], tree)

    return {
        i: (counted(motion, i, n), objectives[i], counted(margins, i, n))
        for i, n in n_samples.items()
    }


def _first_passing(
    lanes: Planning,
    fronts: Sequence[mopso.Result],
    candidates: Sequence[np.ndarray],
    passes: Callable[[int, Pick], bool],
    step: float,
    capacity: int,
) -> tuple[list[Pick | None], list[list[int]], list[Pick | None]]:
    """Each problem's first candidate row whose re-check passes, the problems re-checked
    together in rounds: every problem's first candidate at once (`recheck`), then the next
    for the problems whose candidate failed, and so on.

    Args:
      lanes: the problems as lanes.
      fronts: the P problems' fronts.
      candidates: each problem's rows of its front to try, in order.
      passes: ``passes(problem, pick)``, whether a re-checked candidate is taken.

    Returns:
      ``(passed, rejected, first)``, one entry a problem: the `Pick` that passed (None if
      none did), the rows that failed before it, in order, and the first one tried (None
      without candidates).
    """
    passed = [None] * len(fronts)
    rejected = [[] for _ in fronts]
    first = [None] * len(fronts)
    for round_ in range(max(map(len, candidates), default=0)):
        trying = {
            i: int(rows[round_])
            for i, rows in enumerate(candidates)
            if passed[i] is None and round_ < len(rows)
        }
        if not trying:
            break
        decisions = {i: fronts[i].X[row] for i, row in trying.items()}
        for i, checked in recheck(lanes, decisions, step, capacity).items():
            pick = Pick(trying[i], decisions[i], *checked)
            if passes(i, pick):
                passed[i] = pick
            else:
                rejected[i].append(trying[i])
            first[i] = pick if first[i] is None else first[i]
    return passed, rejected, first


def choose(
    lanes: Planning, fronts: Sequence[mopso.Result], weights, step: float, capacity: int
) -> list[tuple[Pick, list[int]]]:
    """Each problem's pick: the "average best" feasible member that passes its re-check at
    ``step``.

    A front's members feasible at full fidelity are re-checked in `pick_order` (normalised
    over them) until one holds at every re-check sample; with none feasible, the average best
    of all. The problems' candidates are re-checked together, in rounds (`_first_passing`).

    Args:
      lanes: the problems as lanes (`hexjax.planning.search.padded_lanes`), problem i at lane i.
      fronts: the P problems' fronts at full fidelity, each with a member.
      weights: (m,) the pick's weights on the objectives.
      step: s, the re-check's largest step.
      capacity: samples a re-check (`hexjax.planning.settings.check_capacity`).

    Returns:
      ``(pick, rejected)`` a problem: the `Pick` (infeasible when no candidate passed: the
      first one tried) and the rows whose re-check failed before it, in order.
    """
    candidates = []
    for front in fronts:
        feasible = np.flatnonzero(front.CV <= 0)
        rows = feasible if feasible.size else np.arange(front.F.shape[0])
        ordered = rows[pick_order(front.F[rows], weights)]
        candidates.append(ordered if feasible.size else ordered[:1])
    passed, rejected, first = _first_passing(
        lanes, fronts, candidates, lambda i, pick: pick.feasible, step, capacity
    )
    return [(p or f, r) for p, r, f in zip(passed, rejected, first, strict=True)]


def choose_polished(
    lanes: Planning,
    fronts: Sequence[mopso.Result],
    unpolished: Sequence[Pick],
    unpolished_f: Sequence[np.ndarray],
    weights,
    step: float,
    capacity: int,
) -> list[tuple[Pick, list[int], mopso.Result]]:
    """Each problem's pick of its polished front, never worse than its unpolished pick at
    1 kHz.

    A front's feasible members whose objectives dominate or equal the unpolished pick's
    (``unpolished_f``, full fidelity) are re-checked in `pick_order` (the problems together,
    in rounds: `_first_passing`); the first that is feasible at the re-check with
    objectives there dominating or equal to the unpolished pick's wins. With none, the
    unpolished pick stays (its row appended to the front if the polish replaced it).

    Args:
      lanes, weights, step, capacity: as `choose`'s.
      fronts: the P problems' polished fronts.
      unpolished: each problem's pick of its front before the polish (`choose`).
      unpolished_f: (m,) each one's objectives at full fidelity.

    Returns:
      ``(pick, rejected, front)`` a problem: as `choose`'s, and the front, of which
      ``pick.index`` is a row.
    """
    candidates = []
    for front, f in zip(fronts, unpolished_f, strict=True):
        better = np.flatnonzero((front.CV <= 0) & np.all(front.F <= f, axis=1))
        candidates.append(better[pick_order(front.F[better], weights)] if better.size else better)

    def passes(i: int, pick: Pick) -> bool:
        return pick.feasible and bool(np.all(pick.objectives <= unpolished[i].objectives))

    passed, rejected, _ = _first_passing(lanes, fronts, candidates, passes, step, capacity)
    chosen = []
    for front, pick, kept, f, tried in zip(
        fronts, passed, unpolished, unpolished_f, rejected, strict=True
    ):
        if pick is None:
            pick, front = _kept_pick(front, kept, f)
        chosen.append((pick, tried, front))
    return chosen


def _kept_pick(front: mopso.Result, unpolished: Pick, unpolished_f: np.ndarray):
    """``(pick, front)``: the unpolished pick as a row of the polished ``front``, its row
    appended if the polish replaced it."""
    same = np.flatnonzero(np.all(front.X == unpolished.decision, axis=1))
    if not same.size:
        front = front._replace(
            X=np.vstack([front.X, unpolished.decision]),
            F=np.vstack([front.F, unpolished_f]),
            CV=np.append(front.CV, 0.0),
        )
        same = [front.X.shape[0] - 1]
    return unpolished._replace(index=int(same[0])), front
