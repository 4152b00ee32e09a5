"""The excitation job, `hexjax identify --design-excitation`: a motion to record for a fit.

`run` designs the excitation of a config's `identify.excitation`
(`hexjax.identification.excitation`: MOPSO over B-spline motions within the planner's limits,
for the most information of the fit the config's `identify:` section sets up) and writes the
run directory:

- `trajectory.csv`: the motion at the control step, with the columns of `hexjax plan`'s
  (`plan_outputs.write_trajectory`): a robot runs it, `hexjax simulate --reference` tracks it;
- `summary.json`: the information (log det, nats) of the designed motion and of the default
  excitation, the multi-sine of `simulation.multisine_seed` × `reference_scale` in
  `multisine_band_Hz` over the same duration (how the project's recordings are made,
  `configs/cases/identify/`), each with its weakest directions named by parameter, each
  parameter's σ a recording of it predicts (noise as the `identify:` section's) and its least
  margins;
- `joint_space.png`: the design's crank angles, speeds, accelerations and torques against
  the limits.
"""

import functools
import time
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hexjax.config import Config, convert
from hexjax.control import reference
from hexjax.errors import InputError
from hexjax.files.json_file import write_json
from hexjax.identification import excitation, fit, parameters
from hexjax.jobs import identify, plan_outputs, simulate
from hexjax.moo import mopso
from hexjax.planning.trajectory import Margins, least_margins, margins, sampled_motion
from hexjax.viz import plots

__all__ = ["WEAKEST", "Design", "design_problem", "run"]

REPOSITORY = 4  # one objective: the repository keeps the best few
WEAKEST = 3  # directions summary.json names, weakest first


class Design(NamedTuple):
    """A config's excitation design."""

    info: excitation.Information  # how a motion's information is measured
    excitation: excitation.Excitation  # the motion's data
    lower: np.ndarray  # (K · 6,) the decision's bounds
    upper: np.ndarray
    names: list[str]  # (n,) the free coordinates' names
    dt: float  # the control step, s
    n_samples: int  # N, the control steps of the motion, both ends included


def design_problem(config: Config) -> Design:
    """The `Design` of a config's `identify` section.

    Raises:
      InputError: the duration is shorter than one of the fit's windows (named).
    """
    spec = config.identify.excitation
    dt = config.simulation.time_step
    space, start, settings = identify.problem(config, dt)
    n_samples = round(spec.duration / dt) + 1
    if n_samples < settings.window_steps + 1:
        raise InputError(
            f"identify.excitation.duration_s = {spec.duration:g}: shorter than one window of "
            f"identify.window_s ({settings.window_steps} steps of {dt:g} s)"
        )
    nominal = convert.model(config)
    info = excitation.information_problem(
        nominal, space, start, settings, dt, n_samples, config.identify.use_pose
    )
    limits, rest = convert.motion_limits(config), jnp.asarray(config.planner.start.array())
    servo = dict.fromkeys(("speed", "acceleration", "torque"), spec.margin)
    required = Margins(*[0.0] * len(Margins._fields))._replace(**servo)
    duration = jnp.asarray((n_samples - 1) * dt)
    motion = excitation.Excitation(nominal, limits, rest, required, duration)
    bounds = excitation.decision_bounds(limits, rest, spec.control_points, spec.amplitude)
    names = parameters.coordinate_names(space, start)
    return Design(info, motion, *bounds, names, dt, n_samples)


def _default_motion(config: Config, model, dt: float, n_samples: int):
    """The default excitation's motion: the config's multi-sine at the control steps."""
    path = functools.partial(simulate.NAMED_PATHS["multisine"], sim=config.simulation)
    t = jnp.arange(n_samples) * dt
    return sampled_motion(model, t, *reference.sample_path(path, t))


def _assessment(info, names, matrix, motion_margins) -> dict:
    """What summary.json says of one motion: its information, weakest directions, each
    parameter's predicted σ (display units) and its least margins."""
    errors_z, directions = fit.uncertainty(np.asarray(matrix), info.span, 1.0, names)
    _, errors = parameters.in_units(names, np.asarray(info.z), errors_z)
    sigma = {}
    for name, error in zip(names, errors, strict=True):
        unit, factor = identify.display_unit(name)
        sigma[name] = {"sigma": float(error * factor) if np.isfinite(error) else None, "unit": unit}
    return {
        "log_information": float(excitation.log_information(matrix, info.span)),
        "weakest_directions": [
            {"singular_value": d.singular_value, "components": dict(d.components)}
            for d in directions[:WEAKEST]
        ],
        "predicted_sigma": sigma,
        "least_margins": least_margins(motion_margins),
    }


def run(
    config: Config,
    out: Path,
    seed: int = 0,
    *,
    progress: Callable[[int, int], None] | None = None,
) -> dict:
    """Design the config's excitation and write the run directory `out`.

    Args:
      config: the validated config.
      out: existing run directory.
      seed: PRNG seed of the swarm.
      progress: called as ``progress(iterations_done, iterations)`` after each chunk.

    Returns:
      The summary (what summary.json holds).

    Raises:
      InputError: the duration is shorter than a window, or no motion within the limits was
        found (named, with what to change).
    """
    started = time.perf_counter()
    spec = config.identify.excitation
    info, design, lower, upper, names, dt, n_samples = design_problem(config)
    problem = excitation.problem(
        info, design, dt, n_samples, lower, upper, n_devices=jax.device_count()
    )
    callback = None if progress is None else lambda done, _: progress(done, spec.iterations)
    front = mopso.run(
        problem,
        jax.random.PRNGKey(seed),
        spec.particles,
        REPOSITORY,
        spec.iterations,
        callback=callback,
    )
    try:
        decision = front.X[excitation.best(front)]
    except ValueError:
        raise InputError(
            f"no excitation within the limits in {front.evaluations} candidates: a smaller "
            f"identify.excitation.amplitude ({spec.amplitude:g}) or margin ({spec.margin:g}), "
            "or more control_points over the duration"
        ) from None
    gauss_newton = jax.jit(functools.partial(excitation.gauss_newton, info))
    motion_margins = jax.jit(functools.partial(margins, design.model, design.limits))
    designed = jax.jit(excitation.motion, static_argnums=(2, 3))(design, decision, dt, n_samples)
    default = _default_motion(config, design.model, dt, n_samples)
    summary = {
        "designed": _assessment(info, names, gauss_newton(designed), motion_margins(designed)),
        "default_multisine": _assessment(
            info, names, gauss_newton(default), motion_margins(default)
        ),
        "duration_s": float(design.duration),
        "control_points": spec.control_points,
        "windows": int(info.windows.starts.size),
        "window_steps": info.windows.steps,
        "multisine_seed": config.simulation.multisine_seed,
        "evaluations": front.evaluations,
        "seed": seed,
        "wall_s": time.perf_counter() - started,
        "decision": np.asarray(decision).tolist(),
    }
    write_json(out / "summary.json", summary)
    plan_outputs.write_trajectory(out / "trajectory.csv", jax.tree.map(np.asarray, designed))
    limits = design.limits
    plots.joint_space_motion(
        np.asarray(designed.t),
        [np.asarray(x) for x in (designed.q, designed.q_dot, designed.q_ddot, designed.tau)],
        [limits.pose.angle_limit, limits.speed, limits.acceleration, limits.torque],
        out / "joint_space.png",
    )
    return summary
