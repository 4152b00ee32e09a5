"""Reporting of closed-loop runs: metrics, `trajectory.csv`, figures, the cases' report.

Everything here is numpy on a finished run (`hexjax.control.closed_loop.Rollout` with its desired
`Motion`); errors in mm and deg, as the thesis's tables give them.
"""

import dataclasses
from collections.abc import Sequence
from pathlib import Path

import jax
import numpy as np

from hexjax.control import reference, tracking
from hexjax.control.closed_loop import Rollout
from hexjax.files.json_file import write_json
from hexjax.jobs import report_page
from hexjax.mechanism.motion import Motion
from hexjax.viz import plots


@dataclasses.dataclass(frozen=True)
class RunResult:
    """A finished run, in numpy.

    Attributes:
      desired: the desired `Motion` (numpy leaves).
      rollout: the `Rollout` (numpy leaves).
      dt: control step, s.
      summary: the `summarize` dict.
      compile_s: seconds spent compiling (0 when the compiled run was cached).
      run_s: seconds of the compiled run.
    """

    desired: Motion
    rollout: Rollout
    dt: float
    summary: dict
    compile_s: float
    run_s: float


AXIS_KEYS = ("x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg")


def summarize(desired: Motion, rollout: Rollout, dt: float) -> dict:
    """Figures of a run over its healthy steps (those before divergence), as
    `hexjax.control.tracking.figures` computes them.

    Returns:
      dict with `rmse` and `max_error` (each `{x_mm, …, yaw_deg}`, plate pose against the
      desired pose), `chattering` (total variation of τ per second summed over servos, N·m/s),
      `max_abs_torque_Nm`, `diverged`, `diverged_at_s` (None if not), `duration_s`.
    """
    figures = jax.tree.map(np.asarray, tracking.figures(rollout, desired, dt))
    return {
        "rmse": dict(zip(AXIS_KEYS, figures.rmse.tolist(), strict=True)),
        "max_error": dict(zip(AXIS_KEYS, figures.max_error.tolist(), strict=True)),
        "chattering": float(figures.chattering),
        "max_abs_torque_Nm": float(figures.max_abs_torque),
        "diverged": bool(figures.diverged),
        "diverged_at_s": float(figures.healthy_steps * dt) if figures.diverged else None,
        "duration_s": float(np.asarray(desired.t).shape[0] * dt),
    }


def trajectory_table(desired: Motion, rollout: Rollout) -> tuple[list[str], np.ndarray]:
    """Columns and (N, 49) rows of `trajectory.csv` (SI): time, desired and plant pose,
    desired and plant crank angles, torques, adaptive gain diagonals, and the encoders'
    reading of the angles that fed the controller (`q_enc1…6`: a recording, for
    `hexjax identify`)."""
    poses = list(reference.POSE_COLUMNS)
    header = (
        ["t"]
        + [f"{c}_des" for c in poses]
        + poses
        + [f"q_des{i}" for i in range(1, 7)]
        + [f"q{i}" for i in range(1, 7)]
        + [f"tau{i}" for i in range(1, 7)]
        + [f"kp{i}" for i in range(1, 7)]
        + [f"kd{i}" for i in range(1, 7)]
        + [f"q_enc{i}" for i in range(1, 7)]
    )
    trace = rollout.trace
    columns = [
        np.asarray(desired.t)[:, None],
        desired.pose,
        trace.pose,
        desired.q,
        trace.q,
        trace.tau,
        trace.kp,
        trace.kd,
        trace.q_measured,
    ]
    return header, np.concatenate([np.asarray(c) for c in columns], axis=1)


def write_run(out: Path, result: RunResult, title: str) -> dict:
    """Write `summary.json`, `trajectory.csv`, the figures and `report.html` of a run; return
    the summary."""
    out = Path(out)
    header, rows = trajectory_table(result.desired, result.rollout)
    np.savetxt(
        out / "trajectory.csv",
        rows,
        delimiter=",",
        header=",".join(header),
        comments="",
        fmt="%.12g",
    )
    summary = {
        "title": title,
        **result.summary,
        "compile_s": result.compile_s,
        "run_s": result.run_s,
    }
    write_json(out / "summary.json", summary)
    t, trace, desired = result.desired.t, result.rollout.trace, result.desired
    plots.path_3d(desired.pose[:, :3], trace.pose[:, :3], out / "path_3d.png", title)
    plots.pose_tracking(t, desired.pose, trace.pose, out / "pose_tracking.png", title)
    plots.joint_tracking(t, desired.q, trace.q, out / "joints.png", title)
    plots.servo_response(t, {title: servo_signals(result, 0)}, out / "servo1.png", servo=1)
    plots.adaptive_gains(t, trace.kp, trace.kd, out / "gains.png", title)
    report_page.write(out)
    return summary


def servo_signals(result: RunResult, servo: int) -> tuple[np.ndarray, ...]:
    """Angle, speed, acceleration and torque of one servo.

    The acceleration is the backward difference of the speed over a step (a central one
    would cancel a chattering speed's step-to-step zigzag).
    """
    trace = result.rollout.trace
    q_dot = trace.q_dot[:, servo]
    q_ddot = np.diff(q_dot, prepend=q_dot[0]) / result.dt
    return trace.q[:, servo], q_dot, q_ddot, trace.tau[:, servo]


# The thesis's comparison tables: (table, case names, column headings).
CASE_TABLES = (
    ("Table 5-5 (case 1)", ("case1", "case1-dist"), ("disturbance-free", "disturbance")),
    ("Table 5-6 (case 2)", ("case2", "case2-5mp"), ("Mp", "5 Mp")),
    ("Case 3: SMC against ASMC", ("case3-smc", "case3-asmc"), ("SMC", "ASMC")),
    ("Table 5-7 (case 4)", ("case4", "case4-dist"), ("disturbance-free", "disturbance")),
)
# What the extract keeps of the thesis's tables: case 1, worst axis Y.
THESIS_ANCHORS = {
    "case1": {"rmse": {"y_mm": 0.4319}, "max_error": {"y_mm": 1.0644}},
    "case1-dist": {"rmse": {"y_mm": 0.4331}, "max_error": {"y_mm": 1.0656}},
}


def _table_lines(
    heading: str, names: Sequence[str], labels: Sequence[str], summaries: dict[str, dict]
) -> list[str]:
    lines = [f"### {heading}", ""]
    columns = [f"{label} RMSE | {label} max | thesis RMSE / max" for label in labels]
    lines += ["| axis | " + " | ".join(columns) + " |", "|---" * (1 + 3 * len(labels)) + "|"]
    for axis in AXIS_KEYS:
        cells = []
        for name in names:
            summary = summaries.get(name)
            if summary is None:
                cells.append("not run | not run | –")
                continue
            anchor = THESIS_ANCHORS.get(name, {})
            thesis = [anchor.get(kind, {}).get(axis) for kind in ("rmse", "max_error")]
            shown = " / ".join("lost" if v is None else f"{v:.4f}" for v in thesis)
            cells.append(
                f"{summary['rmse'][axis]:.4f} | {summary['max_error'][axis]:.4f} | {shown}"
            )
        lines.append(f"| {axis} | " + " | ".join(cells) + " |")
    lines.append("")
    for name, label in zip(names, labels, strict=True):
        summary = summaries.get(name)
        if summary is not None:
            state = (
                f"diverged at {summary['diverged_at_s']:.3f} s"
                if summary["diverged"]
                else "bounded"
            )
            lines.append(
                f"- {label} (`{name}`): chattering {summary['chattering']:.4g} N·m/s, "
                f"max |τ| {summary['max_abs_torque_Nm']:.4g} N·m, {state}; "
                f"figures in [{name}/]({name}/)"
            )
    return lines + [""]


def write_report(
    out: Path, summaries: dict[str, dict], problems: dict[str, str], plant: str
) -> Path:
    """`report.md`: the thesis's case tables (errors in mm and deg) and links to the figures.

    Args:
      out: report folder (one sub-folder per case).
      summaries: case name -> summary of the cases that ran.
      problems: case name -> why it did not run.
      plant: plant kind, for the heading.
    """
    lines = [
        f"# Closed-loop cases, {plant} plant",
        "",
        "Errors are plate pose minus desired pose: RMSE and max |error| in mm and deg. "
        "The thesis extract keeps only case 1's worst axis (Y); its other numbers are lost.",
        "",
    ]
    for heading, names, labels in CASE_TABLES:
        lines += _table_lines(heading, names, labels, summaries)
    for name, why in problems.items():
        lines.append(f"- `{name}` did not run: {why}")
    path = Path(out) / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path
