"""The planning sweep: many (target or model, seed) planning problems as batched programs.

`hexjax sweep plan` plans every problem of a list — targets from a CSV (``--targets``), a grid
over one or two target coordinates (``--grid x_mm=-150:150:13``, the others at home), or a
grid over config values (``--vary inertia.platform_mass_kg=2:6:5``, each value a new model, not
a new program) — times ``--seeds`` seeds, ``planner.batch_problems`` problems a batched MOPSO
program (`hexjax.planning.plan_batch`, the program a lone `hexjax plan` runs), each with its
own key, repository, pick and 1 kHz re-check, as `hexjax plan` with ``--seed`` of its row. A
target that a leg cannot reach is a row marked unreachable (legs and margins named), not an
error. The run directory holds:

- ``sweep.csv``: one row a problem, inputs × seeds in input order: the target
  (``x_mm … yaw_deg``) or the varied values, ``seed``, the pick's ``time_s``, ``path_length``,
  ``mean_abs_torque_Nm`` (re-checked at 1 kHz), ``feasible``, the least margin of each
  constraint (``margin_reach`` …), ``pick_intervals_at_lower`` (the pick's knot intervals at
  ``planner.interval_s``'s lower bound, 0 to 6: its time may be the box's where > 0),
  ``pareto_size``, ``hypervolume`` (of the feasible front,
  normalised to its own box, `hexjax.moo.indicators.normalized_hypervolumes`) and ``status``;
- ``fronts.npz``: every front, NaN-padded to the repository's capacity + 1 (``F``, ``X``, ``CV``,
  ``size``), with ``inputs`` and ``seeds``;
- ``fronts.png`` (the fronts overlaid, coloured by problem) and, for a grid of targets,
  ``fastest.png``: the fastest feasible motion time of each target (unreachable ones grey),
  the targets whose fastest motion has knot intervals at their lower bound marked (there its
  time may be the decision box's, ``planner.interval_s``, not the servo limits'; with all
  six, it is), as ``summary.json``'s ``decision_bounds`` counts them; both drawn once, at
  the end;
- ``sweep.json`` (the definition) and ``chunks/`` (`hexjax.jobs.sweep.run_chunks`: one file a
  chunk, ``sweep.csv`` rewritten once a chunk).

A chunk's problems go through every stage together (`hexjax.planning.plan_batch`), and its
rows are gathered at once (the hypervolumes by one program). The summary says where the run's
time went: seconds of the search, the check at full fidelity, the polish, the pick and its
re-check, the files, and the whole run (``seconds``).
"""

import time
from collections.abc import Callable
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from hexjax.config import Config, convert, with_overlay
from hexjax.errors import ConfigError, InputError, UnreachablePoseError, clipped
from hexjax.files import saved
from hexjax.files.csv_reader import finite_number, read_table
from hexjax.jobs import plan_problem, sweep
from hexjax.moo.indicators import flat_value, normalized_hypervolumes
from hexjax.planning import STAGES, plan_batch, stack, trajectory
from hexjax.planning.bounds import BOUND_RTOL, bound_contacts, fastest_feasible
from hexjax.planning.settings import batch_problems
from hexjax.planning.trajectory import OBJECTIVE_NAMES, Margins
from hexjax.runtime.limits import check_count
from hexjax.viz import sweep_plots

__all__ = ["TARGET_COLUMNS", "definition", "read_targets", "run"]

TARGET_COLUMNS = ("x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg")
RESULT_COLUMNS = (
    "seed",
    *OBJECTIVE_NAMES,
    "feasible",
    *(f"margin_{name}" for name in Margins._fields),
    "pick_intervals_at_lower",
    "pareto_size",
    "hypervolume",
    "status",
)
CSV = "sweep.csv"
TIMED = (*STAGES, "files")  # where a run's time goes (summary ``seconds``), besides the rest
KINDS = ("targets", "grid", "vary")
# The fields of its `sweep.json` (`definition`) and their checks (`sweep.read_definition`).
DEFINITION_FIELDS = {
    "kind": lambda v: v in KINDS,
    "names": lambda v: sweep.texts(v) and bool(v),
    "inputs": sweep.number_rows,
    "seeds": sweep.whole_list,
    "seed": sweep.whole,
}


def definition_agrees(spec: dict) -> bool:
    """Whether a definition's inputs have a value for each name, and a grid or a variation
    its axes (`sweep.read_definition`'s ``agree``)."""
    axes = spec["kind"] == "targets" or sweep.texts(spec.get("axes"))
    return bool(axes) and len(spec["inputs"][0]) == len(spec["names"])


def read_targets(path: str | Path) -> list[list[float]]:
    """The targets of a CSV, one a row: columns ``x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg``.

    Raises:
      InputError: the file is unreadable or empty (`hexjax.files.csv_reader.read_table`), a column
        is missing or unknown, or a value is not a finite number (row and column named).
    """
    columns, rows = read_table(path, "--targets")
    missing = [c for c in TARGET_COLUMNS if c not in columns]
    unknown = [c for c in columns if c not in TARGET_COLUMNS]
    if missing or unknown:
        found = f"missing column(s) {', '.join(missing)}" if missing else ""
        extra = f"unknown column(s) {clipped(', '.join(unknown))}" if unknown else ""
        raise InputError(
            f"--targets {path}: {'; '.join(filter(None, [found, extra]))}; "
            f"expected the columns {','.join(TARGET_COLUMNS)}"
        )
    if not rows:
        raise InputError(f"--targets {path}: no targets (a header and one row a target)")
    where = f"--targets {path}"
    return [[finite_number(where, n, c, row[c].strip()) for c in TARGET_COLUMNS] for n, row in rows]


def grid_targets(axes: list[sweep.Axis]) -> list[list[float]]:
    """The targets of a grid over one or two target coordinates, the others at home.

    Raises:
      InputError: a coordinate not among `TARGET_COLUMNS`, repeated, or more than two.
    """
    names = [axis.name for axis in axes]
    for name in names:
        if name not in TARGET_COLUMNS:
            raise InputError(f"--grid {name}: one of {', '.join(TARGET_COLUMNS)}")
    if len(set(names)) < len(names) or len(names) > 2:
        raise InputError("--grid: one or two different target coordinates")
    targets = []
    for cell in sweep.grid_values(axes):
        target = [0.0] * len(TARGET_COLUMNS)
        for name, value in zip(names, cell, strict=True):
            target[TARGET_COLUMNS.index(name)] = float(value)
        targets.append(target)
    return targets


def _overlay(names: list[str], values) -> dict:
    """A config overlay setting each dotted key (``inertia.platform_mass_kg``) to its value."""
    overlay: dict = {}
    for name, value in zip(names, values, strict=True):
        *sections, key = name.split(".")
        level = overlay
        for section in sections:
            level = level.setdefault(section, {})
        level[key] = float(value)
    return overlay


def definition(
    config: Config,
    *,
    targets: str | None = None,
    grid: list[str] = (),
    vary: list[str] = (),
    seeds: list[int],
) -> dict:
    """The sweep's definition (`sweep.json`) from the command line's choices, checked.

    Raises:
      InputError: none or more than one of ``targets``, ``grid``, ``vary``; a malformed file
        or axis; more than `sweep.MAX_CELLS` problems (inputs × seeds); ConfigError: a varied
        value the config does not accept (named).
    """
    if sum(map(bool, (targets, grid, vary))) != 1:
        raise InputError("sweep plan: give one of --targets FILE, --grid AXIS…, --vary KEY…")
    if targets:
        inputs = read_targets(targets)
        check_count(len(inputs) * len(seeds), sweep.MAX_CELLS, "--targets × --seeds", sweep.SPLIT)
        return {"kind": "targets", "names": list(TARGET_COLUMNS), "inputs": inputs, "seeds": seeds}
    if grid:
        axes = [sweep.parse_axis(text, "--grid") for text in grid]
        sweep.check_grid([*axes, sweep.Axis("--seeds", tuple(seeds))])
        return {
            "kind": "grid",
            "names": list(TARGET_COLUMNS),
            "axes": list(grid),
            "inputs": grid_targets(axes),
            "seeds": seeds,
        }
    axes = [sweep.parse_axis(text, "--vary") for text in vary]
    names = [axis.name for axis in axes]
    for text, axis in zip(vary, axes, strict=True):
        if "." not in axis.name:
            raise InputError(
                f"--vary {axis.name}: a config key as section.key, e.g. inertia.platform_mass_kg"
            )
        if axis.name.startswith("planner."):
            raise InputError(
                f"--vary {axis.name}: every problem of a sweep has the config's planner; vary "
                "the target with --grid or --targets, the budget with --particles, --iterations"
            )
        for value in axis.values:  # each value on its own; a combination's refusal is its row's
            try:
                with_overlay(config, _overlay([axis.name], [value]))
            except ConfigError as err:
                raise ConfigError(f"--vary {clipped(text)}: the value {value:g}: {err}") from None
    sweep.check_grid([*axes, sweep.Axis("--seeds", tuple(seeds))])
    cells = sweep.grid_values(axes).tolist()
    return {"kind": "vary", "names": names, "axes": list(vary), "inputs": cells, "seeds": seeds}


def _config_of(config: Config, spec: dict, which: int) -> Config:
    """The config of input ``which`` of ``spec``: its varied values or its target.

    Raises:
      ConfigError: a combination of varied values the config refuses (`definition` checked
        each value alone).
    """
    if spec["kind"] == "vary":
        return with_overlay(config, _overlay(spec["names"], spec["inputs"][which]))
    return plan_problem.with_overrides(config, target_mm_deg=spec["inputs"][which])


def run(
    config: Config,
    out: Path,
    spec: dict,
    *,
    progress: Callable[[int, int], None] | None = None,
    notice: Callable[[str], None] | None = None,
) -> dict:
    """Runs (or resumes) the planning sweep of ``spec`` (`definition`) into ``out``.

    ``progress`` and ``notice`` are `hexjax.jobs.sweep.run_chunks`'s.

    Returns:
      The summary (``summary.json``).
    """
    started = time.perf_counter()
    seconds = dict.fromkeys(TIMED, 0.0)
    computing = 0.0  # s in ``compute``, the rest of `sweep.run_chunks` being its files

    def on_stage(stage: str, spent: float) -> None:
        seconds[stage] += spent

    planner = convert.planner_settings(config.planner)
    batch = batch_problems(planner)  # problems a chunk
    n_inputs, seeds = len(spec["inputs"]), spec["seeds"]
    items = [(i, seed) for i in range(n_inputs) for seed in seeds]
    capacity = planner.n_repository + 1  # the polish may keep the unpolished pick beside it
    lower, upper = trajectory.decision_bounds(planner.increment, planner.interval)

    def compute(indices):
        nonlocal computing
        began = time.perf_counter()
        rows = chunk_rows(indices)
        computing += time.perf_counter() - began
        return rows

    def chunk_rows(indices):
        n = len(indices)
        rows = {
            "objectives": np.full((n, len(OBJECTIVE_NAMES)), np.nan),
            "feasible": np.zeros(n, bool),
            "margins": np.full((n, len(Margins._fields)), np.nan),
            "pick_intervals_at_lower": np.zeros(n, int),
            "pareto_size": np.zeros(n, int),
            "hypervolume": np.full(n, np.nan),
            "status": np.full(n, "ok", dtype=object),
            "F": np.full((n, capacity, len(OBJECTIVE_NAMES)), np.nan),
            "CV": np.full((n, capacity), np.nan),
            "X": np.full((n, capacity, trajectory.N_DECISION), np.nan),
        }
        solved = []
        for row, index in enumerate(indices):
            which, seed = items[index]
            try:
                problem = plan_problem.planning_problem(_config_of(config, spec, which))
                solved.append((row, seed, problem))
            except UnreachablePoseError as err:
                rows["status"][row] = f"unreachable: {err}"
            except ConfigError as err:  # a varied model refused, or whose rods miss home
                reason = str(err).removeprefix("invalid config:")
                rows["status"][row] = "unreachable: " + " ".join(reason.split())
        if solved:
            plannings = stack([p for _, _, p in solved])
            keys = jnp.stack([jax.random.key_data(jax.random.key(s)) for _, s, _ in solved])
            plans = plan_batch(plannings, planner, keys, on_stage=on_stage)
            feasible = [result.front.F[result.front.CV <= 0] for result in plans]
            volumes = normalized_hypervolumes(feasible, capacity)
            for (row, _, _), result, volume in zip(solved, plans, volumes, strict=True):
                front, pick = result.front, result.pick
                size = front.F.shape[0]
                rows["objectives"][row] = pick.objectives
                rows["margins"][row] = list(pick.min_margins.values())
                rows["feasible"][row] = pick.feasible
                contacts = bound_contacts(pick.decision, lower, upper)
                rows["pick_intervals_at_lower"][row] = contacts.intervals_at_lower
                rows["pareto_size"][row] = size
                rows["hypervolume"][row] = volume
                rows["F"][row, :size], rows["CV"][row, :size] = front.F, front.CV
                rows["X"][row, :size] = front.X
        rows["status"] = rows["status"].astype(str)
        return rows

    def write(rows):
        n = len(rows["status"])
        table = []
        for i in range(n):
            which, seed = items[i]
            ok = rows["status"][i] == "ok"
            numbers = [*rows["objectives"][i]] if ok else [""] * len(OBJECTIVE_NAMES)
            margins = [*rows["margins"][i]] if ok else [""] * len(Margins._fields)
            at_lower = rows["pick_intervals_at_lower"][i] if ok else ""
            tail = [rows["pareto_size"][i], rows["hypervolume"][i]] if ok else ["", ""]
            table.append(
                [
                    *spec["inputs"][which],
                    seed,
                    *numbers,
                    rows["feasible"][i],
                    *margins,
                    at_lower,
                    *tail,
                    rows["status"][i],
                ]
            )
        sweep.write_csv(out / CSV, [*spec["names"], *RESULT_COLUMNS], table)

    mark = saved.fingerprint("sweep plan", config, definition=spec)
    began = time.perf_counter()
    rows = sweep.run_chunks(
        out, len(items), batch, compute, mark, on_rows=write, progress=progress, notice=notice
    )
    seconds["files"] = time.perf_counter() - began - computing
    began = time.perf_counter()
    inputs = np.array([spec["inputs"][i] for i, _ in items], float)
    np.savez(
        out / "fronts.npz",
        F=rows["F"],
        X=rows["X"],
        CV=rows["CV"],
        size=rows["pareto_size"],
        inputs=inputs,
        seeds=np.array([s for _, s in items]),
    )
    labels = [f"{_label(spec, spec['inputs'][i])}, seed {seed}" for i, seed in items]
    sweep_plots.overlaid_fronts(rows["F"], labels, out / "fronts.png")
    at_lower = bound_contacts(rows["X"], lower, upper).intervals_at_lower  # (problems, capacity)
    if spec["kind"] == "grid":
        axes = [sweep.parse_axis(text, "--grid") for text in spec["axes"]]
        fastest, fastest_at_lower = _fastest_feasible(rows, at_lower, n_inputs)
        sweep_plots.fastest_time_map(
            [a.values for a in axes],
            [a.name for a in axes],
            fastest,
            out / "fastest.png",
            at_lower=fastest_at_lower > 0,
            at_floor=fastest_at_lower == trajectory.N_INTERVALS,
            interval_lower=planner.interval[0],
            flat=flat_value(fastest),
        )
    _, each_at_lower = _fastest_feasible(rows, at_lower, len(items))
    seconds["files"] += time.perf_counter() - began
    status = rows["status"]
    return {
        "problems": len(items),
        "unreachable": int(np.sum(np.char.startswith(status, "unreachable"))),
        "feasible": int(np.sum(rows["feasible"])),
        "decision_bounds": {
            "interval_s": list(planner.interval),
            "rtol": BOUND_RTOL,
            # problems whose fastest feasible member has a Δt at the lower bound, and all six
            "fastest_at_interval_lower": int(np.sum(each_at_lower > 0)),
            "fastest_at_box_floor": int(np.sum(each_at_lower == trajectory.N_INTERVALS)),
            "with_members_at_interval_lower": int(np.sum(np.any(at_lower > 0, axis=1))),
        },
        "batch_problems": batch,
        "n_particles": planner.n_particles,
        "n_iterations": planner.n_iterations,
        "seconds": seconds | {"wall": time.perf_counter() - started},
    }


def _label(spec: dict, values) -> str:
    """A problem's inputs in a legend: the varied values, or a target's non-zero coordinates."""
    shown = [
        f"{name} {value:g}"
        for name, value in zip(spec["names"], values, strict=True)
        if spec["kind"] == "vary" or value != 0
    ]
    return ", ".join(shown) or "home"


def _fastest_feasible(
    rows: dict, at_lower: np.ndarray, n_inputs: int
) -> tuple[np.ndarray, np.ndarray]:
    """The fastest feasible front member of each input over its seeds' fronts.

    Args:
      rows: the sweep's rows, inputs × seeds in input order (``F``, ``CV``).
      at_lower: (problems, capacity) each member's knot intervals at their lower bound.
      n_inputs: inputs (targets, grid cells or varied values); the problems' count for each
        problem alone.

    Returns:
      ``(time, at_lower)``, each (n_inputs,): the least motion time, s (NaN where no member is
      feasible), and that member's knot intervals at their lower bound (0 where none).
    """
    pooled = [a.reshape(n_inputs, -1, *a.shape[2:]) for a in (rows["F"], rows["CV"], at_lower)]
    best = fastest_feasible(pooled[0], pooled[1])[:, None]
    time, fastest_at_lower = (
        np.take_along_axis(a, np.maximum(best, 0), axis=1)[:, 0]
        for a in (pooled[0][..., 0], pooled[2])
    )
    found = best[:, 0] >= 0
    return np.where(found, time, np.nan), np.where(found, fastest_at_lower, 0)
