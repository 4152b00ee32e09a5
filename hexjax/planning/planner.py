"""The optimal path planner, search to pick (SPEC §5, §8.1, §8.2; thesis Chapter 5.1).

`plan` runs the whole pipeline on one `Planning`: the MOPSO search (`search`, at low
fidelity by default), the final repository re-evaluated at full fidelity (`exact_fronts`),
its feasible members polished by gradient (`polish_fronts`) when ``settings.polish``, and
the "average best" feasible member picked and re-checked every ``check_step``
(`choose`, `choose_polished`). `plan_batch` does the same for a batch of problems stacked
along a leading axis (`stack`), each stage one program for the whole batch; `conclude` is
the pipeline after the search, and a lone plan is the batch of one.
"""

import contextlib
import time
from collections.abc import Callable, Iterator, Sequence
from typing import NamedTuple

import jax.numpy as jnp
import numpy as np
from jaxtyping import ArrayLike

from hexjax.moo import mopso
from hexjax.planning.front_polish import polish_fronts
from hexjax.planning.pick import Pick, choose, choose_polished
from hexjax.planning.search import Planning, exact_fronts, padded_lanes, search, stack
from hexjax.planning.settings import PlannerSettings, check_capacity
from hexjax.planning.trajectory import OBJECTIVE_NAMES

__all__ = ["STAGES", "Plan", "conclude", "plan", "plan_batch"]

# The pipeline's stages, as an ``on_stage`` callback names them: the MOPSO search, the
# full-fidelity check of its fronts, the polish, the pick and its re-check (before and after
# the polish).
STAGES = ("search", "check", "polish", "pick")

StageCallback = Callable[[str, float], None]


class Plan(NamedTuple):
    """A planning problem's front, its pick and how they came about.

    Attributes:
      front: the final repository at full fidelity (polished when ``settings.polish``) with
        the search's history and final state; numpy but the state.
      pick: the chosen member with its motion, objectives and margins re-checked every
        ``check_step`` (`Pick`).
      rejected: rows of ``front`` whose re-check failed before the pick, in order.
      fidelity: the search's objectives and feasibility against the full-fidelity ones.
      polished: the polish's counts and cost and the unpolished pick; None without polish.
    """

    front: mopso.Result
    pick: Pick
    rejected: list[int]
    fidelity: dict
    polished: dict | None


def conclude(
    plannings: Planning,
    searched: Sequence[mopso.Result],
    settings: PlannerSettings,
    *,
    on_stage: StageCallback | None = None,
) -> list[Plan]:
    """The `Plan` of each search front ``searched`` (`search`) of P problems ``plannings``
    (stacked, P ≤ `batch_problems`): the fronts at full fidelity (`exact_fronts`), polished
    (`polish_fronts`) when ``settings.polish``, and their picks re-checked every
    ``settings.check_step`` (`choose`, `choose_polished`).

    Every stage runs the P problems as one program over `batch_problems` lanes
    (`padded_lanes`), the program a lone plan runs; only which members go on, and the pick's
    next candidates, are each problem's own, on the host. ``on_stage``, if given, is called
    as ``on_stage(stage, seconds)`` after each stage (`STAGES`), its device work done.
    """
    lanes = padded_lanes(plannings, settings)
    capacity = check_capacity(settings)
    with _timed(on_stage, "check"):
        fronts = exact_fronts(lanes, searched) if settings.fidelity == "low" else list(searched)
    with _timed(on_stage, "pick"):
        chosen = choose(lanes, fronts, settings.weights, settings.check_step, capacity)
    picks, rejected = (list(column) for column in zip(*chosen, strict=True))
    fidelities = [_fidelity_summary(*pair, settings) for pair in zip(fronts, searched, strict=True)]
    polished = [None] * len(fronts)
    if settings.polish:
        unpolished_f = [front.F[pick.index] for front, pick in zip(fronts, picks, strict=True)]
        with _timed(on_stage, "polish"):
            fronts, polished = polish_fronts(lanes, fronts, settings)
        with _timed(on_stage, "pick"):
            chosen = choose_polished(
                lanes, fronts, picks, unpolished_f, settings.weights, settings.check_step, capacity
            )
        for summary, unpolished, (_, also_rejected, _) in zip(polished, picks, chosen, strict=True):
            summary["unpolished_pick"] = dict(
                zip(OBJECTIVE_NAMES, unpolished.objectives.tolist(), strict=True)
            )
            summary["rejected_at_check"] = also_rejected
        picks, _, fronts = (list(column) for column in zip(*chosen, strict=True))
    return [Plan(*plan) for plan in zip(fronts, picks, rejected, fidelities, polished, strict=True)]


@contextlib.contextmanager
def _timed(on_stage: StageCallback | None, stage: str) -> Iterator[None]:
    """Reports the block's wall seconds as ``on_stage(stage, seconds)``, where given."""
    started = time.perf_counter()
    yield
    if on_stage is not None:
        on_stage(stage, time.perf_counter() - started)


def plan(
    planning: Planning,
    settings: PlannerSettings,
    key: ArrayLike,
    *,
    state: mopso.State | None = None,
    callback: Callable[[int, mopso.State], None] | None = None,
    on_stage: StageCallback | None = None,
) -> Plan:
    """Plans the motion of one problem: search, full-fidelity check, polish, pick.

    `plan_batch` with this one problem, so that its plan equals the problem's among others.

    Args:
      planning: the problem (`make_planning`).
      settings: the planner's settings.
      key: a PRNG key, typed or raw (2,); ignored with ``state``.
      state: the search's batch state, to resume (as ``callback`` gets it).
      callback: called on the host as ``callback(iterations_done, state)`` after each
        ``settings.checkpoint_every`` iterations (progress, checkpoints).
      on_stage: called on the host as ``on_stage(stage, seconds)`` after each stage
        (`STAGES`), its device work done.

    Returns:
      The `Plan`.
    """
    keys = jnp.asarray(key)[None]
    (result,) = plan_batch(
        stack([planning]), settings, keys, states=state, callback=callback, on_stage=on_stage
    )
    return result


def plan_batch(
    plannings: Planning,
    settings: PlannerSettings,
    keys: ArrayLike,
    *,
    states: mopso.State | None = None,
    callback: Callable[[int, mopso.State], None] | None = None,
    on_stage: StageCallback | None = None,
) -> list[Plan]:
    """Plans P problems stacked along a leading axis (`stack`), P ≤ `batch_problems`: one
    search program for all, then their fronts checked, polished and picked together
    (`conclude`).

    Args:
      plannings: the problems, stacked (every array with a leading axis P).
      settings: the planner's settings.
      keys: (P,) typed or (P, 2) raw PRNG keys, one a problem; ignored with ``states``.
      states: the search's batch states, to resume (as ``callback`` gets them).
      callback, on_stage: as `plan`'s.

    Returns:
      One `Plan` a problem, in order; each equal to `plan` of its problem and key.
    """
    with _timed(on_stage, "search"):
        searched = search(plannings, keys, settings, states=states, callback=callback)
    return conclude(plannings, searched, settings, on_stage=on_stage)


def _fidelity_summary(
    front: mopso.Result, searched: mopso.Result, settings: PlannerSettings
) -> dict:
    """How the search's objectives and feasibility compare with the full-fidelity ones."""
    summary = {"search": settings.fidelity, "search_dtype": settings.search_dtype}
    if settings.fidelity == "low":
        scale = np.where(front.F != 0, np.abs(front.F), 1.0)  # absolute where it is 0
        error = np.abs(searched.F - front.F) / scale
        summary |= {
            "quadrature_nodes": settings.quadrature_nodes,
            "largest_relative_error": dict(
                zip(OBJECTIVE_NAMES, error.max(axis=0).tolist(), strict=True)
            ),
            "infeasible_at_full": np.flatnonzero((searched.CV <= 0) & (front.CV > 0)).tolist(),
        }
    return summary
