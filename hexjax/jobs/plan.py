"""The optimal path planner job (SPEC §4–§5, thesis Chapter 3.2 and 5.1).

`run` builds the planning problem of a config (`config.planner`), runs the whole-swarm
MOPSO with a checkpoint of its state every ``checkpoint_every`` iterations (at low fidelity
by default: quadrature on the knot spans, SPEC §8.1), re-evaluates the final repository at
full fidelity (``n_samples``; a member that fails there is infeasible), picks the "average
best" feasible member (equal weights on objectives normalised over them, or the config's
weights), re-samples the pick every ``check_step`` (1 ms) and re-checks it against every
constraint in float64 — the next best feasible member if it fails — and writes the run
directory:

- ``summary.json``: the pick's objectives, feasibility and least margins, the front size,
  evaluations, wall seconds;
- ``pareto.csv``: the final repository, objectives then decision variables;
- ``trajectory.csv``: the pick at 1 kHz, ``t, x … yaw, q1…q6, qd1…qd6, qdd1…qdd6,
  tau1…tau6`` in SI units;
- ``pareto_front.png``, ``task_space.png``, ``joint_space.png`` (thesis Figs 5.15–5.18);
- ``report.html``: the summary table and the figures (`hexjax.jobs.report_page`);
- ``checkpoint.npz``: the latest MOPSO state and the seed; `run` with ``resume=True``
  continues from it and ends with exactly the front of an uninterrupted run.
"""

import functools
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hexjax import archive, mopso, plots, polish, program_cache, sharding, trajectory
from hexjax.config import Config, with_overlay
from hexjax.dynamics import Model
from hexjax.errors import UnreachablePoseError
from hexjax.jobs import convert, report_page
from hexjax.kinematics import check_reachable
from hexjax.motion import Motion
from hexjax.runs import write_json
from hexjax.trajectory import OBJECTIVE_NAMES, Margins, MotionLimits

CHECKPOINT = "checkpoint.npz"
AXES = ("x", "y", "z", "roll", "pitch", "yaw")
DECISION_NAMES = tuple(
    f"c{n}_{axis}" for axis in AXES for n in range(3, 3 + trajectory.N_INCREMENTS)
) + tuple(f"dt{j}_s" for j in range(1, trajectory.N_INTERVALS + 1))
TRAJECTORY_COLUMNS = (
    ("t",) + AXES + tuple(f"{name}{i}" for name in ("q", "qd", "qdd", "tau") for i in range(1, 7))
)


class Planning(NamedTuple):
    """A config's planning problem and what it is built from."""

    problem: mopso.Problem  # the search's, at the config's fidelity
    exact: mopso.Problem  # at full fidelity (``n_samples``); ``problem`` when that is full
    model: Model
    limits: MotionLimits
    start: np.ndarray  # (6,) P_0, SI
    end: np.ndarray  # (6,) P_e, SI
    key: str  # digest of what its programs depend on besides their arguments (program_cache)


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
        return {name: float(np.min(m)) for name, m in self.margins._asdict().items()}

    @property
    def feasible(self) -> bool:
        """Whether every constraint holds at every re-check sample."""
        return all(m > 0 for m in self.min_margins.values())


class Plan(NamedTuple):
    """Outcome of `run`."""

    front: mopso.Result  # the final repository and the run's history
    pick: Pick
    seed: int
    wall_s: float  # seconds of this call, compilation included
    summary: dict  # what summary.json holds


def with_overrides(
    config: Config,
    *,
    target_mm_deg=None,
    n_particles: int | None = None,
    n_iterations: int | None = None,
    polish: bool | None = None,
) -> Config:
    """``config`` with another target pose (mm, deg), budget or polish in its planner section.

    Raises:
      ConfigError: naming the planner field and its allowed range (e.g. ``n_particles``).
    """
    updates = {}
    if target_mm_deg is not None:
        keys = ("x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg")
        updates["target"] = dict(zip(keys, target_mm_deg, strict=True))
    if n_particles is not None:
        updates["n_particles"] = n_particles
    if n_iterations is not None:
        updates["n_iterations"] = n_iterations
    if polish is not None:
        updates["polish"] = polish
    return with_overlay(config, {"planner": updates} if updates else {})


@functools.lru_cache(maxsize=8)
def planning_problem(config: Config) -> Planning:
    """The planning problem of ``config.planner`` (cached: one compilation per config).

    The swarm is dealt out over every device of JAX's default backend: on a CPU, one per
    core after `hexjax.xla_cpu.one_device_per_core`, as `hexjax plan` calls it.

    Raises:
      UnreachablePoseError: a leg cannot reach the start or the target pose (named).
    """
    spec = config.planner
    model = convert.model(config)
    start, end = spec.start.array(), spec.target.array()
    for name, pose in (("start", start), ("target", end)):
        try:
            check_reachable(model.geometry, pose)
        except UnreachablePoseError as err:
            raise UnreachablePoseError(f"planner.{name}: {err}") from None
    limits = convert.motion_limits(config)
    lower, upper = trajectory.decision_bounds(spec.increment, spec.interval)
    args = (model, limits, jnp.asarray(start), jnp.asarray(end), spec.n_samples, lower, upper)
    batch_size = spec.evaluation_batch or (1 if jax.default_backend() == "cpu" else None)
    batch = dict(batch_size=batch_size, n_devices=jax.device_count())
    nodes = spec.quadrature_nodes if spec.fidelity == "low" else None
    exact = trajectory.problem(*args, **batch)
    problem = exact if nodes is None else trajectory.problem(*args, **batch, quadrature_nodes=nodes)
    # The model, limits and poses are the problems' data (arguments), not constants: one
    # exported program serves every problem of these sizes, whatever its target or model.
    key = program_cache.digest(spec.n_samples, lower, upper, batch, nodes)
    return Planning(problem, exact, model, limits, start, end, key)


def _programs(planning: Planning) -> Callable:
    """``call(name, fn, *args) -> fn(*args)`` for ``planning``'s programs: through the
    `hexjax.program_cache` when the compilation cache is on, else directly (``fn`` jitted)."""
    cache = program_cache.default()
    if cache is None:
        return lambda name, fn, *args: fn(*args)
    return lambda name, fn, *args: cache(program_cache.digest(planning.key, name), fn, *args)


def pick_order(objectives: np.ndarray, weights) -> np.ndarray:
    """Rows from the "average best" member on: weighted sums of min-max normalised objectives,
    ascending (ties in row order).

    Args:
      objectives: (k, m) objectives of the repository, k >= 1.
      weights: (m,) non-negative weights (the thesis: equal).

    Returns:
      (k,) row indices.
    """
    lowest, highest = objectives.min(axis=0), objectives.max(axis=0)
    spread = np.where(highest > lowest, highest - lowest, 1.0)
    return np.argsort(((objectives - lowest) / spread) @ np.asarray(weights, float), stable=True)


def pick_index(objectives: np.ndarray, weights) -> int:
    """Row of the "average best" member: the first of `pick_order`."""
    return int(pick_order(objectives, weights)[0])


_evaluate = jax.jit(mopso.evaluate)


def exact_front(planning: Planning, front: mopso.Result) -> mopso.Result:
    """The final repository with its objectives and violations at full fidelity.

    The whole fixed-size repository goes through one program (its empty rows skipped), so
    that every front size reuses it. A member the search found feasible may not be at full
    fidelity: its violation says so.
    """
    repository = front.state.repository
    points = _programs(planning)(
        "exact", _evaluate, planning.exact, repository.members.x, repository.valid
    )
    valid = np.asarray(repository.valid)
    return front._replace(F=np.asarray(points.f)[valid], CV=np.asarray(points.cv)[valid])


def check_capacity(spec) -> int:
    """Samples of the longest motion the bounds allow (six longest intervals), at check_step."""
    return _check_count(trajectory.N_INTERVALS * spec.interval[1], spec.check_step)


def _check_count(duration: float, step: float) -> int:
    return math.ceil(round(duration / step, 9)) + 1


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
    computed in one program of ``capacity`` samples (`check_capacity`) for every duration.
    """
    duration = float(np.sum(decision[-trajectory.N_INTERVALS :]))
    n_samples = _check_count(duration, step)
    if n_samples > capacity:
        raise ValueError(f"a {duration:g} s motion needs {n_samples} > {capacity} samples")
    motion, objectives, margins = _programs(planning)(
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


# Least margins the polish keeps at low fidelity: of speed, acceleration and torque, the
# quadrature's instants saw up to 0.008, 0.047 and 0.025 more than 1000 samples
# (`benchmarks/bench_fidelity.py --interval 0.05 0.25`); the pose margins agreed.
POLISH_REQUIRED = Margins(0.0, 0.0, 0.0, 0.0, 0.0, 0.05, 0.05, 0.05)
POLISH_SETTINGS = dict(penalty=100.0, temperature=0.01)  # ρ on the violation, smooth max's T
# The polish's cost in low-fidelity evaluations: one gradient (a front's worth vmapped on one
# device: 5.55, 4.51 and 14.98 by round on a loaded 2-core CPU, `benchmarks/bench_plan.py
# --gradient-cost`) and one full-fidelity evaluation of its result (6.0 against 0.36–0.46 ms a
# candidate on 2 devices).
GRADIENT_EVALUATIONS = 5.5
FULL_EVALUATIONS = 15.0


@functools.partial(jax.jit, static_argnames=("n_nodes", "steps"))
def _polish_members(
    model, limits, start, end, lower, upper, x, f, settings, required, n_nodes, steps
):
    """Every row of ``x (k, d)`` (objectives ``f (k, m)``) polished; see `hexjax.polish`."""
    lowest = jnp.min(f, axis=0)
    spread = jnp.maximum(jnp.max(f, axis=0) - lowest, 1e-12)

    def evaluate(y):
        return trajectory.evaluate_quadrature(model, limits, start, end, n_nodes, y, required)

    def one(x, f):
        return polish.polish(evaluate, x, f, lower, upper, lowest, spread, settings, steps)

    return jax.vmap(one)(x, f)


def polish_front(planning: Planning, front: mopso.Result, spec) -> tuple[mopso.Result, dict]:
    """The front after every feasible member's gradient polish, at full fidelity.

    Each feasible member descends its Chebyshev scalarisation at low fidelity
    (`hexjax.polish`, ``polish_steps`` steps), the result is evaluated at full fidelity and
    replaces the member if it is feasible there and dominates or equals it; the members
    then re-enter by dominance (the dominated ones leave).

    Returns:
      ``(front, summary)``: the polished front (the same arrays' layout as ``front``) and the
      polish's counts and cost.
    """
    feasible = front.CV <= 0
    if not feasible.any():
        return front, {"members": 0, "accepted": 0, "evaluations_equivalent": 0.0}
    capacity = front.state.repository.valid.shape[0]
    rows = np.flatnonzero(feasible)
    x = np.zeros((capacity, front.X.shape[1]))
    f = np.tile(front.F[rows[0]], (capacity, 1))  # padding, inside the front's range
    x[: rows.size], f[: rows.size] = front.X[rows], front.F[rows]
    x[rows.size :] = front.X[rows[0]]
    settings = polish.Settings(spec.polish_learning_rate, **POLISH_SETTINGS)
    steps, nodes = spec.polish_steps, spec.quadrature_nodes
    programs = _programs(planning)
    polished, _ = programs(
        f"polish {nodes} {steps}",
        functools.partial(_polish_members, n_nodes=nodes, steps=steps),
        planning.model,
        planning.limits,
        planning.start,
        planning.end,
        planning.problem.lower,
        planning.problem.upper,
        x,
        f,
        settings,
        POLISH_REQUIRED,
    )
    active = np.arange(capacity) < rows.size
    points = programs("exact", _evaluate, planning.exact, polished, active)
    y, f_y, cv_y = (np.asarray(a)[: rows.size] for a in (polished, points.f, points.cv))
    accepted = (cv_y <= 0) & np.all(f_y <= front.F[rows], axis=1)
    X, F, CV = front.X.copy(), front.F.copy(), front.CV.copy()
    X[rows[accepted]], F[rows[accepted]], CV[rows[accepted]] = (
        y[accepted],
        f_y[accepted],
        cv_y[accepted],
    )
    keep = np.asarray(_nondominated(jnp.asarray(F), jnp.asarray(CV)))
    summary = {
        "members": int(rows.size),
        "accepted": int(accepted.sum()),
        "steps": steps,
        "evaluations_equivalent": rows.size * (steps * GRADIENT_EVALUATIONS + FULL_EVALUATIONS),
    }
    return front._replace(X=X[keep], F=F[keep], CV=CV[keep]), summary


_nondominated = jax.jit(archive.nondominated_mask)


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


def solve_batch(
    plannings: list[Planning],
    seeds: list[int],
    spec,
    *,
    states: mopso.State | None = None,
    callback: Callable[[int, mopso.State], None] | None = None,
) -> list[mopso.Result]:
    """MOPSO on up to ``spec.batch_problems`` planning problems as one batched program.

    The batch always holds ``spec.batch_problems`` problems, the missing ones placeholders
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
    count = len(plannings)
    if not 1 <= count <= spec.batch_problems:
        raise ValueError(f"{count} problems: between 1 and batch_problems {spec.batch_problems}")
    if len({p.key for p in plannings}) != 1:
        raise ValueError("the problems of a batch must be of one kind (the same Planning.key)")
    problems = jax.tree.map(lambda *a: jnp.stack(a), *[p.problem for p in plannings])
    keys = jnp.stack([jax.random.key_data(jax.random.key(s)) for s in seeds])
    fronts = mopso.run_batch(
        sharding.pad(problems, spec.batch_problems),
        sharding.pad(keys, spec.batch_problems),
        spec.n_particles,
        spec.n_repository,
        spec.n_iterations,
        live=np.arange(spec.batch_problems) < count,
        callback=callback,
        chunk=spec.checkpoint_every,
        states=states,
        programs=_programs(plannings[0]),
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
    summary = _summary(front, fidelity, polished, pick, rejected, seed, wall_s, spec)
    _write_outputs(out, planning, front, pick, summary)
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


def _summary(
    front: mopso.Result,
    fidelity: dict,
    polished: dict | None,
    pick: Pick,
    rejected: list[int],
    seed: int,
    wall_s: float,
    spec,
) -> dict:
    return {
        "pick": {
            "objectives": dict(zip(OBJECTIVE_NAMES, pick.objectives.tolist(), strict=True)),
            "swarm_objectives": dict(
                zip(OBJECTIVE_NAMES, front.F[pick.index].tolist(), strict=True)
            ),
            "feasible": pick.feasible,
            "min_margins": pick.min_margins,
            "index": pick.index,
            "rejected_at_check": rejected,
            "weights": list(spec.weights),
            "check_samples": int(pick.motion.t.shape[0]),
            "check_step_s": float(pick.motion.t[1] - pick.motion.t[0]),
            "decision": dict(zip(DECISION_NAMES, pick.decision.tolist(), strict=True)),
        },
        "pareto_size": int(front.F.shape[0]),
        "pareto_feasible": int(np.sum(front.CV <= 0)),
        "fidelity": fidelity,
        **({} if polished is None else {"polish": polished}),
        "evaluations": front.evaluations,
        "wall_s": wall_s,
        "seed": seed,
        "n_particles": spec.n_particles,
        "n_iterations": spec.n_iterations,
        "n_samples": spec.n_samples,
        "history": front.history,
    }


def _write_csv(path: Path, columns, rows: np.ndarray) -> None:
    np.savetxt(path, rows, delimiter=",", header=",".join(columns), comments="", fmt="%.10g")


def _write_outputs(out: Path, planning: Planning, front, pick: Pick, summary: dict) -> None:
    write_json(out / "summary.json", summary)
    _write_csv(out / "pareto.csv", OBJECTIVE_NAMES + DECISION_NAMES, np.hstack([front.F, front.X]))
    m = pick.motion
    rows = np.column_stack([m.t, m.pose, m.q, m.q_dot, m.q_ddot, m.tau])
    _write_csv(out / "trajectory.csv", TRAJECTORY_COLUMNS, rows)
    limits = planning.limits
    plots.pareto_front(
        front.F,
        pick.index,
        out / "pareto_front.png",
        equal_weights_pick=pick_index(front.F, np.ones(front.F.shape[1])),
        feasible=front.CV <= 0,
    )
    plots.task_space_path(m.t, m.pose, planning.start, planning.end, out / "task_space.png")
    plots.joint_space_motion(
        m.t,
        [m.q, m.q_dot, m.q_ddot, m.tau],
        [limits.pose.angle_limit, limits.speed, limits.acceleration, limits.torque],
        out / "joint_space.png",
    )
    report_page.write(out)
