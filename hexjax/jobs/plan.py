"""The optimal path planner job (SPEC §4–§5, thesis Chapter 3.2 and 5.1): config in, files out.

`run` builds the planning problem of a config (`hexjax.jobs.plan_problem`) and its
`hexjax.planning.PlannerSettings` (`hexjax.config.convert.planner_settings`), plans it
(`hexjax.planning.plan`: the whole-swarm MOPSO, at low fidelity by default, the final
repository at full fidelity, the polish, the pick re-checked at 1 kHz) with a checkpoint of
the search every ``checkpoint_every`` iterations, and writes the run directory
(`hexjax.jobs.plan_outputs`: ``summary.json``, ``pareto.csv``, ``trajectory.csv``, the figures
and ``report.html``) with:

- ``checkpoint.npz``: the latest MOPSO state, with the fingerprint of the run (`fingerprint`:
  its config and seed, `hexjax.files.saved`); `run` with ``resume=True`` continues from it and ends
  with exactly the front of an uninterrupted run, and refuses one another run saved.
"""

import time
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import jax

from hexjax.config import Config, convert
from hexjax.files import saved
from hexjax.jobs import plan_outputs
from hexjax.jobs.plan_problem import planning_problem
from hexjax.moo import mopso
from hexjax.planning import Plan, plan

CHECKPOINT = saved.CHECKPOINT


class PlanRun(NamedTuple):
    """Outcome of `run`."""

    plan: Plan  # the front at full fidelity, the pick and its re-check, the diagnostics
    seed: int
    wall_s: float  # seconds of this call, compilation included
    summary: dict  # what summary.json holds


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
) -> PlanRun:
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
      The `PlanRun`.

    Raises:
      SavedFileError: with ``resume``, a checkpoint that is damaged or another run's
        (`hexjax.files.saved.load`), before any computation.
    """
    started = time.perf_counter()
    out = Path(out)
    settings, mark = convert.planner_settings(config.planner), fingerprint(config, seed)
    state = None
    if resume and (out / CHECKPOINT).exists():
        state = mopso.state_from_arrays(saved.load(out / CHECKPOINT, mark))
    planning = planning_problem(config)

    def on_chunk(done: int, state: mopso.State) -> None:
        saved.save(out / CHECKPOINT, mopso.state_arrays(state), mark)
        if progress is not None:
            progress(done, settings.n_iterations)

    result = plan(planning, settings, jax.random.key(seed), state=state, callback=on_chunk)
    wall_s = time.perf_counter() - started
    summary = plan_outputs.summarize(result, seed, wall_s, settings)
    plan_outputs.write_run(out, planning, result.front, result.pick, summary)
    return PlanRun(result, seed, wall_s, summary)
