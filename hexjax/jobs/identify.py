"""The identify job: recordings of the plant in, its fitted parameters out.

`problem` turns a config's `identify:` section into the fit's space and settings; `run` reads
the recordings (`hexjax.files.recording_csv`), fits, and writes the run directory:

- `identified.yaml`: the config with the fitted plant as its model (plate and payload as one
  plate: mass, COM, the inertia's diagonal; crank and rod inertias; the friction, one value
  for the six servos, the mean of per-joint ones) and the servo's lag and bias and the
  encoders' offsets as its `simulation.plant` (no other mismatch), for `--config` of
  `simulate`, `plan` and `tune` (`simulated_parameters` gives a config's own plant in the
  fit's terms: the overlay an exact fit would write);
- `report.md` and `summary.json`: the estimates ± σ, which are identified, the weakest
  directions named by parameter, the fit's angle RMS and, with a held-out recording, its
  prediction error under the fitted and under the nominal model;
- `fit.png`: measured against predicted encoder readings over the first windows.
"""

import math
from collections.abc import Callable
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from hexjax.config import Config, convert, with_overlay
from hexjax.errors import InputError
from hexjax.files.json_file import write_json
from hexjax.files.recording_csv import read_recording
from hexjax.identification import fit, parameters, shooting
from hexjax.viz import plots

__all__ = [
    "check_lengths",
    "held_out_settings",
    "display_unit",
    "estimates_table",
    "identified_overlay",
    "problem",
    "read_recordings",
    "run",
    "simulated_parameters",
]

STEP_TOLERANCE = 1e-6  # relative: recordings of one fit share their control step


def problem(config: Config, dt: float):
    """The fit's free space, starting parameters and settings of a config, for step `dt` s."""
    spec = config.identify
    start = parameters.nominal_parameters(convert.model(config), spec.torque_lag_guess)
    shared = ("viscous_friction", "coulomb_friction")
    space = tuple(
        parameters.Free(
            name,
            *getattr(spec.bounds, name),
            shared=name in shared and not spec.per_joint_friction,
        )
        for name in parameters.FIELDS
        if name in spec.fit
    )
    # a start outside its box (a lag guess, a mass scale's bounds) moved into it
    inside = {f.name: jnp.clip(getattr(start, f.name), f.lower, f.upper) for f in space}
    start = start.replace(**inside)
    noise = shooting.Noise(
        *map(jnp.asarray, (spec.angle_noise, spec.position_noise, spec.orientation_noise))
    )
    settings = fit.Settings(
        window_steps=max(1, round(spec.window / dt)),
        windows=spec.windows,
        iterations=spec.iterations,
        noise=noise,
        instrumental_steps=spec.instrumental_steps,
        unidentified_spread=spec.unidentified_spread,
    )
    return space, start, settings


def read_recordings(paths) -> tuple[tuple[shooting.Recording, ...], float]:
    """The recordings of `paths` and their shared time step, s.

    Raises:
      InputError: a recording is unreadable or bad (`read_recording`), or the recordings'
        steps differ.
    """
    recordings, dt = [], None
    for path in paths:
        recording, step = read_recording(path)
        if dt is not None and abs(step - dt) > STEP_TOLERANCE * dt:
            raise InputError(
                f"recording {path}: its time step {step:g} s is not the first recording's "
                f"{dt:g} s; the recordings of one fit share their control step"
            )
        dt = step if dt is None else dt
        recordings.append(recording)
    return tuple(recordings), dt


def held_out_settings(config: Config, settings: fit.Settings, dt: float) -> fit.Settings:
    """The held-out check's settings: the fit's, its windows `identify.held_out_window` long."""
    return settings._replace(window_steps=max(1, round(config.identify.held_out_window / dt)))


def check_lengths(
    config: Config, paths, recordings, settings: fit.Settings, dt: float, held_out: bool
) -> None:
    """Refuse a recording shorter than one window: the fit's (`identify.window`), or for the
    held-out one (the last, with ``held_out``) the check's (`identify.held_out_window`).

    Args:
      settings: the fit's (`problem`'s).

    Raises:
      InputError: naming the recording, its rows, the window and its field.
    """
    held = held_out_settings(config, settings, dt)
    for index, (path, recording) in enumerate(zip(paths, recordings, strict=True)):
        last = held_out and index == len(paths) - 1
        steps, key = (
            (held.window_steps, "held_out_window_s")
            if last
            else (settings.window_steps, "window_s")
        )
        if recording.q.shape[0] < steps + 1:
            raise InputError(
                f"recording {path}: {recording.q.shape[0]} rows, fewer than one window of "
                f"identify.{key} ({steps} steps + 1); a shorter window or a longer recording"
            )


def identified_overlay(config: Config, params: parameters.PlantParameters) -> dict:
    """The overlay (YAML keys, SI) that makes `config`'s model and plant the fitted ones."""
    model = parameters.plant_model(params, convert.model(config))
    inertia = np.asarray(model.platform_inertia)
    return {
        "inertia": {
            "platform_mass_kg": float(model.platform_mass),
            "platform_com_m": np.asarray(model.platform_com).tolist(),
            "platform_inertia_kg_m2": np.diagonal(inertia).tolist(),
            "crank_inertia_kg_m2": float(model.crank_inertia),
            "rotor_inertia_kg_m2": float(model.rotor_inertia),
            "rod_mass_kg": float(model.rod_mass),
        },
        "friction": {
            "viscous_N_m_s_rad": float(np.mean(model.viscous_friction)),
            "coulomb_N_m": float(np.mean(model.coulomb_friction)),
        },
        "simulation": {
            "plant": {
                "platform_mass_scale": 1.0,
                "payload_mass_kg": 0.0,
                "viscous_friction_N_m_s_rad": 0.0,
                "coulomb_friction_N_m": 0.0,
                "torque_lag_s": float(params.torque_lag),
                "torque_bias_N_m": float(params.torque_bias),
                "encoder_offset_rad": np.asarray(params.encoder_offset).tolist(),
            }
        },
    }


def simulated_parameters(config: Config) -> parameters.PlantParameters:
    """The plant a config simulates, as `PlantParameters` on its model: what an exact fit of
    its recordings finds (`simulation.plant`'s plate mass scale, a payload at the plate's COM,
    the model's friction plus the plant's, the servo's lag and bias, the encoders' offsets).

    `identified_overlay(config, simulated_parameters(config))` is then the overlay an exact
    identification writes: the config's plant as its model (the plant's mismatch folded in).
    """
    spec = config.simulation.plant
    start = parameters.nominal_parameters(convert.model(config), spec.torque_lag)
    as_array = lambda value: jnp.asarray(value, start.torque_lag.dtype)
    offset = jnp.broadcast_to(as_array(spec.encoder_offset), start.encoder_offset.shape)
    return start.replace(
        platform_mass_scale=as_array(spec.platform_mass_scale),
        payload_mass=as_array(spec.payload_mass),
        viscous_friction=start.viscous_friction + spec.viscous_friction,
        coulomb_friction=start.coulomb_friction + spec.coulomb_friction,
        torque_bias=as_array(spec.torque_bias),
        encoder_offset=offset,
    )


def display_unit(name: str) -> tuple[str, float]:
    """The unit a coordinate is reported in and its factor from SI."""
    field = name.split(".")[0]
    units = {
        "platform_com": ("mm", 1e3),
        "payload_position": ("mm", 1e3),
        "payload_mass": ("kg", 1.0),
        "platform_moments": ("kg m²", 1.0),
        "viscous_friction": ("N·m·s/rad", 1.0),
        "coulomb_friction": ("N·m", 1.0),
        "torque_lag": ("ms", 1e3),
        "torque_bias": ("N·m", 1.0),
        "encoder_offset": ("deg", 180 / math.pi),
    }
    return units.get(field, ("", 1.0))


def estimates_table(out: fit.Identification) -> list[dict]:
    """A row a coordinate: name, unit, estimate and σ in that unit, identified."""
    rows = []
    for name, value, error, ok in zip(
        out.names, out.values, out.errors, out.identified, strict=True
    ):
        unit, factor = display_unit(name)
        rows.append(
            {
                "name": name,
                "unit": unit,
                "estimate": float(value * factor),
                "sigma": float(error * factor) if np.isfinite(error) else None,
                "identified": bool(ok),
            }
        )
    return rows


def _report(rows, out: fit.Identification, held_out: dict | None) -> str:
    lines = ["# Identified plant", "", "| parameter | estimate | σ | unit | identified |"]
    lines.append("|---|---:|---:|---|---|")
    for row in rows:
        sigma = "—" if row["sigma"] is None else f"{row['sigma']:.3g}"
        ok = "yes" if row["identified"] else "**no**"
        lines.append(f"| {row['name']} | {row['estimate']:.6g} | {sigma} | {row['unit']} | {ok} |")
    lines += ["", "## Directions the data determine least", ""]
    for d in out.directions[:3]:
        parts = " ".join(f"{w:+.2f}·{n}" for n, w in d.components)
        flag = " (unidentifiable)" if d in out.unidentified else ""
        lines.append(
            f"- singular value {d.singular_value:.3g}, σ {d.sigma:.3g} spans{flag}: {parts}"
        )
    rms = np.degrees(out.angle_rms)
    lines += ["", f"Fit: angle residual RMS per joint {np.array2string(rms, precision=4)} deg, "]
    lines[-1] += f"whitened residual scale σ̂ {out.residual_scale:.3f}, correlation time "
    lines[-1] += f"{out.correlation_time:.3g} samples (σ scaled by its square root)."
    lines[-1] += " Estimator: " + (
        "instrumental variables (the reference's torques)."
        if out.instrumental
        else "least squares."
    )
    if held_out is not None:
        lines += [
            "",
            f"Held-out recording, predicted in windows of {held_out['window_s']:g} s "
            f"(`identify.held_out_window_s`): angle RMS {held_out['identified_rms_deg']:.4g} deg "
            f"under the identified model, {held_out['nominal_rms_deg']:.4g} deg under the nominal.",
        ]
    return "\n".join(lines) + "\n"


def run(
    config: Config,
    recordings: list[str | Path],
    out: Path,
    *,
    held_out: str | Path | None = None,
    progress: Callable[[int, float], None] | None = None,
) -> tuple[dict, list[dict]]:
    """Fit the config's `identify:` parameters to the recordings; write the run directory.

    Returns:
      the summary and the estimates' rows (`estimates_table`).

    Raises:
      InputError: a bad recording (named).
    """
    paths = [*recordings, *([held_out] if held_out else [])]
    data, dt = read_recordings(paths)
    space, start, settings = problem(config, dt)
    check_lengths(config, paths, data, settings, dt, held_out=bool(held_out))
    train, test = (data[:-1], data[-1]) if held_out else (data, None)
    if not config.identify.use_pose:
        train = tuple(r._replace(pose=None) for r in train)
    nominal = convert.model(config)
    result = fit.identify(nominal, train, space, start, settings, dt, progress)
    held = None
    if test is not None:
        held_settings = held_out_settings(config, settings, dt)
        fitted_rms, _ = fit.prediction_error(nominal, test, result.params, held_settings, dt)
        nominal_rms, _ = fit.prediction_error(nominal, test, start, held_settings, dt)
        held = {
            "window_s": held_settings.window_steps * dt,
            "identified_rms_deg": float(np.degrees(np.sqrt(np.mean(fitted_rms**2)))),
            "nominal_rms_deg": float(np.degrees(np.sqrt(np.mean(nominal_rms**2)))),
        }
    identified = with_overlay(config, identified_overlay(config, result.params))
    identified.dump(out / "identified.yaml")
    rows = estimates_table(result)
    summary = {
        "estimates": rows,
        "unidentified_directions": [
            {"singular_value": d.singular_value, "components": dict(d.components)}
            for d in result.unidentified
        ],
        "angle_rms_deg": np.degrees(result.angle_rms).tolist(),
        "residual_scale": result.residual_scale,
        "correlation_time": result.correlation_time,
        "iterations": result.least_squares.iterations,
        "cost": result.least_squares.cost,
        "costs": list(result.least_squares.costs),
        "instrumental_steps": result.solution.iterations if result.instrumental else 0,
        "instrumental_cost": result.solution.cost if result.instrumental else None,
        "held_out": held,
        "windows": int(sum(w.starts.size for w in result.windows)),
        "window_steps": settings.window_steps,
        "used_pose": all(r.pose is not None for r in train),
    }
    write_json(out / "summary.json", summary)
    (out / "report.md").write_text(_report(rows, result, held))
    _plot_fit(train[0], result, dt, out / "fit.png")
    return summary, rows


FIGURE_WINDOWS = 6  # the first recording's windows drawn in fit.png


def _plot_fit(recording, result: fit.Identification, dt: float, path: Path) -> None:
    """Measured against predicted encoder readings over the first windows, a gap between."""
    first = result.windows[0]
    count = min(FIGURE_WINDOWS, first.starts.size)
    index = first.starts[:count, None] + np.arange(first.steps + 1)[None]
    gap = np.full((count, 1, 6), np.nan)
    joined = lambda x: np.concatenate([x, gap], axis=1).reshape(-1, 6)
    t = np.concatenate([index * dt, np.full((count, 1), np.nan)], axis=1).ravel()
    measured, predicted = np.asarray(recording.q)[index], result.predicted[:count]
    title = "identified model: measured and predicted encoder readings, first windows"
    plots.joint_tracking(
        t, joined(measured), joined(predicted), path, title, labels=("measured", "predicted")
    )
