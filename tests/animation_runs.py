"""Run folders of a small synthetic motion, as `hexjax plan` and `hexjax simulate` write them,
for the animation and report tests (no planner, no simulation run)."""

from pathlib import Path

import numpy as np

from hexjax.control.reference import POSE_COLUMNS
from hexjax.files.json_file import write_json
from hexjax.jobs import plan_outputs
from tests.helpers import default_config

DURATION = 0.8  # s: a sub-second motion, like a fast pick
START_X, END_X, END_YAW = -0.1, 0.1, np.radians(8.0)  # m, m, rad: a cone binds at the end
DESIRED_OFFSET = np.array([0.0, 0.02, 0.0, 0.0, 0.0, 0.0])  # desired minus plant pose, SI


def motion(n: int = 801) -> tuple[np.ndarray, np.ndarray]:
    """Times (n,) s and poses (n, 6) SI: x from START_X to END_X and yaw from 0 to END_YAW,
    along a smooth step (at rest at both ends)."""
    t = np.linspace(0.0, DURATION, n)
    s = t / DURATION
    step = s**3 * (10 - 15 * s + 6 * s**2)
    pose = np.zeros((n, 6))
    pose[:, 0] = START_X + (END_X - START_X) * step
    pose[:, 5] = END_YAW * step
    return t, pose


def _csv(path: Path, header, rows) -> None:
    np.savetxt(path, rows, delimiter=",", header=",".join(header), comments="", fmt="%.12g")


PLAN_SUMMARY = {
    "pick": {
        "objectives": {"time_s": DURATION, "path_length": 0.2345, "mean_abs_torque_Nm": 1.5},
        "feasible": True,
        "min_margins": {"reach": 0.25, "servo_angle": 0.4},
        "weights": [1, 1, 1],
    },
    "pareto_size": 8,
    "pareto_feasible": 7,
    "n_particles": 8,
    "n_iterations": 4,
    "evaluations": 40,
    "wall_s": 12.5,
    "seed": 0,
}
SIMULATE_SUMMARY = {
    "title": "ASMC, nominal analytic plant",
    "rmse": dict.fromkeys(("x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg"), 20.0),
    "max_error": dict.fromkeys(("x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg"), 20.0),
    "chattering": 3.25,
    "max_abs_torque_Nm": 2.5,
    "diverged": False,
    "diverged_at_s": None,
    "duration_s": DURATION,
    "compile_s": 1.0,
    "run_s": 0.25,
}


def write_plan_run(out: Path) -> Path:
    """A plan run folder: config.yaml, trajectory.csv (the plan's columns), summary.json."""
    out.mkdir(parents=True, exist_ok=True)
    default_config().dump(out / "config.yaml")
    t, pose = motion()
    rows = np.zeros((t.size, len(plan_outputs.TRAJECTORY_COLUMNS)))
    rows[:, 0], rows[:, 1:7] = t, pose
    _csv(out / "trajectory.csv", plan_outputs.TRAJECTORY_COLUMNS, rows)
    write_json(out / "summary.json", PLAN_SUMMARY)
    return out


def write_simulate_run(out: Path) -> Path:
    """A simulate run folder: trajectory.csv with the desired pose DESIRED_OFFSET away."""
    out.mkdir(parents=True, exist_ok=True)
    default_config().dump(out / "config.yaml")
    t, pose = motion()
    header = ["t", *(f"{c}_des" for c in POSE_COLUMNS), *POSE_COLUMNS]
    _csv(out / "trajectory.csv", header, np.column_stack([t, pose + DESIRED_OFFSET, pose]))
    write_json(out / "summary.json", SIMULATE_SUMMARY)
    return out
