"""The outputs of a `hexjax plan` run: ``summary.json``, the CSV files, the figures, the page.

- ``summary.json``: the pick's objectives, feasibility and least margins, the front size,
  the members, the pick and the fastest feasible member on a bound of the decision box
  (`bounds_summary`), evaluations, wall seconds (`summarize`);
- ``pareto.csv``: the final repository, objectives then decision variables;
- ``trajectory.csv``: the pick at 1 kHz, ``t, x … yaw, q1…q6, qd1…qd6, qdd1…qdd6,
  tau1…tau6`` in SI units;
- ``pareto_front.png``, ``task_space.png``, ``joint_space.png`` (thesis Figs 5.15–5.18);
- ``report.html``: the summary table and the figures (`hexjax.jobs.report_page`).
"""

from pathlib import Path

import numpy as np

from hexjax.files.json_file import write_json
from hexjax.jobs import report_page
from hexjax.mechanism.motion import Motion
from hexjax.moo import mopso
from hexjax.planning import Pick, Plan, PlannerSettings, Planning, trajectory
from hexjax.planning.bounds import BOUND_RTOL, GROUPS, bound_contacts, fastest_feasible
from hexjax.planning.pick import pick_index
from hexjax.planning.trajectory import OBJECTIVE_NAMES
from hexjax.viz import plots

AXES = ("x", "y", "z", "roll", "pitch", "yaw")
DECISION_NAMES = tuple(
    f"c{n}_{axis}" for axis in AXES for n in range(3, 3 + trajectory.N_INCREMENTS)
) + tuple(f"dt{j}_s" for j in range(1, trajectory.N_INTERVALS + 1))
TRAJECTORY_COLUMNS = (
    ("t",) + AXES + tuple(f"{name}{i}" for name in ("q", "qd", "qdd", "tau") for i in range(1, 7))
)


def summarize(result: Plan, seed: int, wall_s: float, settings: PlannerSettings) -> dict:
    """What ``summary.json`` holds: the pick, the front's size and feasibility, the
    fidelity and polish summaries, the budget, the seed and the search's history."""
    front, pick, rejected, fidelity, polished = result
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
            "weights": list(settings.weights),
            "check_samples": int(pick.motion.t.shape[0]),
            "check_step_s": float(pick.motion.t[1] - pick.motion.t[0]),
            "decision": dict(zip(DECISION_NAMES, pick.decision.tolist(), strict=True)),
        },
        "pareto_size": int(front.F.shape[0]),
        "pareto_feasible": int(np.sum(front.CV <= 0)),
        "decision_bounds": bounds_summary(front, pick, settings),
        "fidelity": fidelity,
        **({} if polished is None else {"polish": polished}),
        "evaluations": front.evaluations,
        "wall_s": wall_s,
        "seed": seed,
        "n_particles": settings.n_particles,
        "n_iterations": settings.n_iterations,
        "n_samples": settings.n_samples,
        "history": front.history,
    }


def bounds_summary(front: mopso.Result, pick: Pick, settings: PlannerSettings) -> dict:
    """Where the front sits on the decision box (`hexjax.planning.bounds`): the box, the
    members with a variable of each group at each bound, and the decision variables at a
    bound of the pick and of the fastest feasible member (None without one)."""
    lower, upper = trajectory.decision_bounds(settings.increment, settings.interval)
    contacts = bound_contacts(front.X, lower, upper)

    def named(decision):  # {group: {side: names of its variables at that bound}}
        at, names = bound_contacts(decision, lower, upper), np.array(DECISION_NAMES)
        return {
            group: {side: names[columns][m[columns]].tolist() for side, m in at._asdict().items()}
            for group, columns in GROUPS.items()
        }

    fastest = int(fastest_feasible(front.F, front.CV))
    return {
        "interval_s": list(settings.interval),
        "increment": list(settings.increment),
        "rtol": BOUND_RTOL,
        "members": contacts.members(),
        "pick": named(pick.decision),
        "fastest_feasible": None
        if fastest < 0
        else {"time_s": float(front.F[fastest, 0]), **named(front.X[fastest])},
    }


def _write_csv(path: Path, columns, rows: np.ndarray) -> None:
    np.savetxt(path, rows, delimiter=",", header=",".join(columns), comments="", fmt="%.10g")


def write_trajectory(path: Path, motion: Motion) -> None:
    """A motion as ``trajectory.csv`` (`TRAJECTORY_COLUMNS`, SI): what `hexjax simulate`
    tracks as its reference and `hexjax animate` shows."""
    m = motion
    _write_csv(
        path, TRAJECTORY_COLUMNS, np.column_stack([m.t, m.pose, m.q, m.q_dot, m.q_ddot, m.tau])
    )


def write_run(
    out: Path, planning: Planning, front: mopso.Result, pick: Pick, summary: dict
) -> None:
    """Writes the run's files (module docstring) into the run directory ``out``."""
    write_json(out / "summary.json", summary)
    _write_csv(out / "pareto.csv", OBJECTIVE_NAMES + DECISION_NAMES, np.hstack([front.F, front.X]))
    m = pick.motion
    write_trajectory(out / "trajectory.csv", m)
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
