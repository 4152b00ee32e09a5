"""`report.html` of a plan or simulate run directory, from the files the run wrote there.

The page (`hexjax.viz.report_html`) holds the run's summary table, its animation (the first
`*.gif` or `*.mp4` in the folder; `hexjax animate` writes `animation.gif`) and its figures;
that of `simulate --all`, a table of its cases and links to their pages.
Writing it reads `summary.json` and lists the folder: milliseconds, so every plan and
simulate run writes it, and `hexjax animate` writes it again with the animation.
"""

import json
from pathlib import Path

from hexjax.errors import InputError
from hexjax.viz import report_html
from hexjax.viz.report_html import Figure, Table

REPORT = "report.html"
FIGURES = {
    "plan": (
        Figure("Pareto front: pairwise trade-offs and the 3-D view", "pareto_front.png"),
        Figure("The pick in task space", "task_space.png"),
        Figure("The pick's servo motion against the limits", "joint_space.png"),
    ),
    "simulate": (
        Figure("Plate position, desired and plant", "path_3d.png"),
        Figure("Pose tracking and error", "pose_tracking.png"),
        Figure("Crank angles", "joints.png"),
        Figure("Servo 1: angle, speed, acceleration, torque", "servo1.png"),
        Figure("Adaptive gains", "gains.png"),
    ),
    "cases": (Figure("Servo 1, SMC against ASMC (case 3)", "case3_servo1.png"),),
}
_OBJECTIVES = (
    ("time_s", "motion time [s]", 1.0),
    ("path_length", "path length [mm]", 1e3),
    ("mean_abs_torque_Nm", "mean |τ| [N·m]", 1.0),
)


def run_kind(summary: dict) -> str:
    """What ran, from what its summary holds: "plan", "simulate" or "cases" (`--all`)."""
    for key, kind in (("pick", "plan"), ("rmse", "simulate"), ("cases", "cases")):
        if key in summary:
            return kind
    raise InputError(
        "summary.json is neither a plan's (no `pick`), a simulation's (no `rmse`) "
        "nor a report of cases' (no `cases`)"
    )


def _state(summary: dict) -> str:
    """A simulation's end: "bounded" or when it diverged."""
    if summary["diverged"]:
        return f"diverged at {summary['diverged_at_s']:.3f} s"
    return "bounded"


def _plan_tables(summary: dict) -> list[Table]:
    pick = summary["pick"]
    rows = [
        (label, f"{pick['objectives'][name] * scale:.4g}") for name, label, scale in _OBJECTIVES
    ]
    rows.append(("feasible at the re-check step", "yes" if pick["feasible"] else "no"))
    rows += [(f"least margin: {name}", f"{v:+.3f}") for name, v in pick["min_margins"].items()]
    rows += [
        (
            "Pareto front",
            f"{summary['pareto_size']} members, {summary['pareto_feasible']} feasible",
        ),
        *_box_rows(summary),
        ("pick weights (time, length, torque)", ", ".join(f"{w:g}" for w in pick["weights"])),
        ("swarm × iterations", f"{summary['n_particles']} × {summary['n_iterations']}"),
        ("evaluations", str(summary["evaluations"])),
        ("wall [s]", f"{summary['wall_s']:.1f}"),
        ("seed", str(summary["seed"])),
    ]
    return [Table("The pick", ("quantity", "value"), rows)]


def _box_rows(summary: dict) -> list[tuple[str, str]]:
    """The knot intervals on their lower bound (`hexjax.jobs.plan_outputs.bounds_summary`) of
    the pick, the fastest feasible member and the front; none for a run older than that."""
    if (bounds := summary.get("decision_bounds")) is None:
        return []
    fastest = bounds["fastest_feasible"]
    shown = [f"the pick's {len(bounds['pick']['interval']['lower'])}"]
    if fastest is not None:
        at = len(fastest["interval"]["lower"])
        shown.append(f"the fastest member's {at} ({fastest['time_s']:.4g} s)")
    shown.append(f"on {bounds['members']['interval']['lower']} members")
    label = f"knot intervals at their lower bound, {bounds['interval_s'][0]:g} s"
    return [(label, ", ".join(shown))]


def _simulate_tables(summary: dict) -> list[Table]:
    axes = [
        (axis, f"{rmse:.4f}", f"{summary['max_error'][axis]:.4f}")
        for axis, rmse in summary["rmse"].items()
    ]
    rows = [
        ("state", _state(summary)),
        ("duration [s]", f"{summary['duration_s']:g}"),
        ("chattering [N·m/s]", f"{summary['chattering']:.4g}"),
        ("max |τ| [N·m]", f"{summary['max_abs_torque_Nm']:.4g}"),
        ("compile / run [s]", f"{summary['compile_s']:.1f} / {summary['run_s']:.2f}"),
    ]
    return [
        Table("Plate pose error (mm, deg)", ("axis", "RMSE", "max |error|"), axes),
        Table("Run", ("quantity", "value"), rows),
    ]


def _cases_tables(summary: dict) -> list[Table]:
    rows = []
    for name, case in summary["cases"].items():
        worst = max(case["rmse"], key=case["rmse"].get)
        errors = f"{case['rmse'][worst]:.4f}", f"{case['max_error'][worst]:.4f}"
        chattering = f"{case['chattering']:.4g}"
        rows.append((name, case["title"], worst, *errors, chattering, _state(case)))
    header = ("case", "title", "worst axis", "RMSE", "max |error|", "chattering [N·m/s]", "state")
    return [Table("Cases: the worst axis of each (mm, deg)", header, rows)]


def _animation(run_dir: Path) -> Figure | None:
    found = sorted(run_dir.glob("*.gif")) + sorted(run_dir.glob("*.mp4"))
    return Figure("The motion (hexjax animate)", found[0].name) if found else None


def write(run_dir: str | Path) -> Path:
    """Write `run_dir/report.html` from its `summary.json` and figures; returns its path.

    Raises:
      InputError: no readable `summary.json`, or one of no plan, simulation or cases.
    """
    run_dir = Path(run_dir)
    try:
        summary = json.loads((run_dir / "summary.json").read_text())
    except (OSError, ValueError) as err:
        raise InputError(f"{run_dir}: no readable summary.json ({err})") from None
    kind = run_kind(summary)
    notes = [f"Run folder {run_dir.resolve()}; configuration in config.yaml, data in the CSVs."]
    animation, links = _animation(run_dir), []
    if kind == "plan":
        title, tables = f"Optimal path plan: {run_dir.name}", _plan_tables(summary)
    elif kind == "simulate":
        title = f"{summary.get('title', 'Closed loop')}: {run_dir.name}"
        tables = _simulate_tables(summary)
    else:
        title, tables = f"Closed-loop cases: {run_dir.name}", _cases_tables(summary)
        notes += [f"{name} did not run: {why}" for name, why in summary["not_run"].items()]
        links = [
            Figure(f"{name}: its report", f"{name}/{REPORT}")
            for name in summary["cases"]
            if (run_dir / name / REPORT).exists()
        ]
    if animation is None and kind != "cases":
        notes.append(f"No animation yet: `hexjax animate {run_dir}` draws one into this page.")
    figures = [f for f in FIGURES[kind] if (run_dir / f.file).exists()]
    return report_html.write(run_dir / REPORT, title, notes, tables, animation, figures, links)
