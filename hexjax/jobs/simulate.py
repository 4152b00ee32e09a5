"""The simulate job: a config (a case on a base, overrides) in, a closed-loop run out.

`configure` builds the `Config` of one run, `run_config` simulates it (one compiled
`hexjax.control.rollout`, shared by every run of the same shapes), and `run_cases`
runs the thesis's cases into one report (`hexjax.jobs.simulate_report`).
"""

import functools
import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from hexjax.config import (
    DEFAULT_CONFIG,
    Config,
    ConfigError,
    convert,
    load_case,
    load_config,
    with_overlay,
)
from hexjax.control import reference
from hexjax.control.rollout import AnalyticPlant, rollout
from hexjax.errors import InputError
from hexjax.files import pose_csv
from hexjax.files.json_file import write_json
from hexjax.files.yaml_loader import read_yaml
from hexjax.jobs import report_page
from hexjax.jobs.simulate_report import (
    CASE_TABLES,
    RunResult,
    servo_signals,
    summarize,
    write_report,
    write_run,
)
from hexjax.mechanism.motion import Motion
from hexjax.mjx import plant as mjx_plant
from hexjax.runtime.limits import check_memory
from hexjax.viz import plots

__all__ = [
    "RunResult",
    "build_reference",
    "case_path",
    "check_reference",
    "check_steps",
    "configure",
    "reference_samples",
    "rollout_inputs",
    "run_cases",
    "run_config",
]


# The desired paths `simulation.reference` names, (t, the simulation section) -> poses; any
# other reference is a CSV of poses.
NAMED_PATHS = {
    "thesis": lambda t, sim: reference.thesis_test_path(t, sim.reference_scale),
    "multisine": lambda t, sim: reference.multisine_path(
        t, sim.multisine_seed, sim.reference_scale, sim.multisine_band
    ),
}


# Bytes a closed-loop step keeps, float64: the desired `Motion` (t and six (6,) rows) once,
# and each run's `closed_loop.Trace` (eight (6,) rows); XLA's temporaries come on top.
DESIRED_STEP_BYTES, RUN_STEP_BYTES = 8 * (1 + 6 * 6), 8 * 8 * 6
MIN_STEPS = 2  # a run's figures (chattering: a difference of torques) need two steps


def check_steps(config: Config, end: float | None = None, runs: int = 1) -> int:
    """The control steps of a run of `end` s (default `simulation.duration`) at the config's
    time step, checked before anything is allocated: two or more, and ``runs`` runs side by
    side (a gain grid's chunk) within the machine's memory (`hexjax.runtime.limits.check_memory`).

    Raises:
      ConfigError: a time step too long for the duration, or too short for the memory.
    """
    sim = config.simulation
    end = sim.duration if end is None else end
    steps = round(end / sim.time_step)
    given = f"simulation.duration_s = {end:g} and time_step_s = {sim.time_step:g}"
    if steps < MIN_STEPS:
        raise ConfigError(
            f"{given}: {steps} control step(s); a run needs {MIN_STEPS} or more: time_step_s "
            f"at most duration_s / {MIN_STEPS}"
        )
    runs_text = f" of each of {runs:,} runs side by side" if runs > 1 else ""
    try:
        check_memory(
            steps * (DESIRED_STEP_BYTES + runs * RUN_STEP_BYTES),
            f"{given}: {steps:,} control steps{runs_text}",
            "a longer time_step_s or a shorter duration_s"
            + (", or fewer cells a chunk (--chunk)" if runs > 1 else ", or split the run"),
        )
    except InputError as err:
        raise ConfigError(str(err)) from None
    return steps


def reference_samples(config: Config) -> tuple[np.ndarray, np.ndarray] | None:
    """The samples of a config's CSV reference, times (M,) s and poses (M, 6) SI
    (`hexjax.files.pose_csv.read_pose_csv`); None for a named path (`NAMED_PATHS`).

    Raises:
      InputError: the CSV is missing (for case 4: it needs `hexjax plan` output) or malformed.
    """
    if config.simulation.reference in NAMED_PATHS:
        return None
    path = Path(config.simulation.reference)
    if not path.exists():
        raise InputError(
            f"reference {path} does not exist: a planned path is `hexjax plan --out DIR` "
            "output (DIR/trajectory.csv); or point simulation.reference (in the config or "
            "a case file) at a CSV with columns t, x, y, z, roll, pitch, yaw (SI)"
        )
    return pose_csv.read_pose_csv(path)


def _run_end(config: Config, samples: tuple[np.ndarray, np.ndarray] | None) -> float:
    """A run's length, s: the config's duration, or its CSV reference's if that is longer."""
    duration = config.simulation.duration
    return duration if samples is None else max(duration, float(samples[0][-1] - samples[0][0]))


def check_reference(config: Config, runs: int = 1) -> int:
    """`check_steps` of a run over its whole reference (a CSV's length, if longer than the
    duration), the CSV read and checked: everything `build_reference` can refuse but reach,
    before any work.

    Raises:
      InputError: see `reference_samples` and `check_steps`.
    """
    return check_steps(config, _run_end(config, reference_samples(config)), runs)


def build_reference(config: Config) -> Motion:
    """The desired motion of a run, checked for reach: the config's `simulation.reference`.

    "thesis" is the Chapter 5.2 test path (amplitudes × `reference_scale`), "multisine" the
    multi-sine of `multisine_seed` (× `reference_scale`, in `multisine_band`); anything else a
    CSV of poses, interpolated and held at its last pose; the run lasts the config's duration
    or the CSV's, whichever is longer.

    Raises:
      InputError: the CSV is missing (for case 4: it needs `hexjax plan` output).
      ConfigError: too few steps, or too many for the memory (`check_steps`).
      kinematics.UnreachablePoseError: the path leaves the reachable workspace.
    """
    sim = config.simulation
    dt = sim.time_step
    samples = reference_samples(config)
    steps = check_steps(config, _run_end(config, samples))
    if samples is None:
        times = jnp.arange(steps) * dt
        poses = reference.sample_path(functools.partial(NAMED_PATHS[sim.reference], sim=sim), times)
    else:
        sample_times, sample_poses = samples
        times = sample_times[0] + np.arange(steps) * dt
        poses = reference.interpolate_poses(sample_times, sample_poses, times)
    geom = convert.geometry(config)
    desired = reference.joint_reference(geom, jnp.asarray(times), *map(jnp.asarray, poses))
    reference.check_path_reachable(geom, desired)
    return desired


CASE_DIR = Path("configs/cases")


def case_path(case: str | Path) -> Path:
    """A case file: `case` itself if it is a file, else `configs/cases/<case>.yaml`."""
    path = Path(case)
    return path if path.is_file() else CASE_DIR / f"{case}.yaml"


def configure(
    config: str | Path | None,
    *,
    case: str | Path | None = None,
    reference_csv: str | Path | None = None,
    controller_params: str | Path | None = None,
    plant: str | None = None,
) -> tuple[Config, str]:
    """The config of one run, and its title: a base config, a case on it, then overrides.

    Args:
      config: base config YAML, in place of the case's own `base:`; None: the case's base (or
        `hexjax.config.DEFAULT_CONFIG` without a case, or for a case naming none).
      case: case name or file (see `hexjax.config.load_case`); none: the base config as it is.
      reference_csv: a pose CSV to track instead of the case's path.
      controller_params: YAML file of a `control:` section overriding the controller's
        parameters (as the tuning job writes them).
      plant: "analytic" or "mjx", instead of the case's plant.

    Raises:
      ConfigError: unreadable files or an invalid result; too few or too many steps.
      InputError: a CSV reference that is missing or malformed (`reference_samples`).
    """
    cfg, title = _configured(config, case, reference_csv, controller_params, plant)
    check_reference(cfg)  # before a run folder
    return cfg, title


def _configured(config, case, reference_csv, controller_params, plant) -> tuple[Config, str]:
    """`configure`'s config and title, its reference not yet checked."""
    if case is None:
        cfg, title = load_config(config or DEFAULT_CONFIG), "ASMC, nominal analytic plant"
    else:
        cfg, title = load_case(case_path(case), config)
    overlay: dict[str, Any] = {}
    if controller_params is not None:
        params = read_yaml(controller_params, "controller params")
        if not isinstance(params, dict) or set(params) - {"control"}:
            raise ConfigError(f"{controller_params}: expected only a `control:` section")
        overlay.update(params)
    simulation: dict[str, Any] = {}
    if reference_csv is not None:
        simulation["reference"] = str(reference_csv)
    if plant is not None:
        simulation["plant"] = {"kind": plant}
    if simulation:
        overlay["simulation"] = simulation
    return with_overlay(cfg, overlay), title


def rollout_inputs(
    config: Config, seed: int = 0, unroll_stages: bool = True
) -> tuple[tuple, dict[str, Any]]:
    """The arguments of `hexjax.control.rollout` for a config: ``(plant data, nominal model,
    controller params, desired motion, scenario, key)`` and its static keywords (the
    analytic plant's RK4 stages unrolled with ``unroll_stages``)."""
    sim = config.simulation
    plant_model = convert.plant_model(config)
    if sim.plant.kind == "mjx":
        torque_limit = config.servo.torque_limit
        plant_arg = mjx_plant.make_hexapod(
            plant_model,
            torque_limit,
            timestep=sim.time_step,
            integrator=sim.plant.mjx_integrator,
            impl=sim.plant.mjx_impl,
        )
        plant_of = mjx_plant.closed_loop_plant
    else:
        plant_arg, plant_of = plant_model, AnalyticPlant(unroll_stages)
    args = (
        plant_arg,
        convert.model(config),
        convert.controller_params(config.control),
        build_reference(config),
        convert.scenario(config),
        jax.random.PRNGKey(seed),
    )
    static = dict(
        plant_of=plant_of,
        controller_kind=config.control.controller,
        switching=config.control.switching,
        dt=sim.time_step,
    )
    return args, static


def run_config(config: Config, seed: int = 0, unroll_stages: bool = False) -> RunResult:
    """Simulate what a config describes: its controller on its plant along its reference.

    The analytic plant's RK4 stages are rolled by default (`unroll_stages`): for one run
    that is the faster program (the thesis's 10 s default on the 2-core CPU: compiled in
    17.9 s against 26.0 s unrolled, and run in 1.0 s against 1.5 s).
    """
    sim = config.simulation
    args, static = rollout_inputs(config, seed, unroll_stages)
    desired = args[3]
    start = time.perf_counter()
    compiled = rollout.lower(*args, **static).compile()
    compile_s = time.perf_counter() - start
    start = time.perf_counter()
    run = jax.block_until_ready(compiled(*args))
    run_s = time.perf_counter() - start
    desired, run = jax.tree.map(np.asarray, (desired, run))
    return RunResult(
        desired,
        run,
        sim.time_step,
        summarize(desired, run, sim.time_step),
        compile_s,
        run_s,
    )


def run_cases(
    config: str | Path,
    out: Path,
    *,
    reference_csv: str | Path | None = None,
    controller_params: str | Path | None = None,
    plant: str | None = None,
    seed: int = 0,
    resume: bool = False,
    progress: Callable[[str], None] | None = None,
) -> tuple[dict[str, dict], dict[str, str]]:
    """Run every case of `CASE_TABLES` into `out/<case>/`, then write `out/report.md` and
    `out/report.html`.

    A case that cannot run (case 4 without `hexjax plan` output, a path out of reach) is
    reported, not fatal. Each case's `summary.json` is its checkpoint: with `resume`, a case
    that has one is not run again (the SMC/ASMC servo figure then needs both case-3 runs).

    Args:
      config: base config YAML of every case.
      out: report folder.
      reference_csv: a pose CSV in place of the planned path of the cases that track one
        (case 4's; the others keep theirs).
      controller_params: as `configure`'s, for every case.
      plant: "analytic" or "mjx" for every case; none: each case's own.
      seed: sensor-noise seed.
      resume: keep the cases already in `out` (an interrupted report's).
      progress: called with each case name before it runs.

    Returns:
      case name -> summary of those that ran, and case name -> why the others did not.
    """
    summaries, problems, servo1 = {}, {}, {}
    for _, names, _ in CASE_TABLES:
        for name in names:
            done = Path(out) / name / "summary.json"
            if resume and done.exists():
                summaries[name] = json.loads(done.read_text())
                continue
            if progress is not None:
                progress(name)
            try:
                cfg, title = _configured(config, name, None, controller_params, plant)
                if reference_csv is not None and cfg.simulation.reference not in NAMED_PATHS:
                    cfg = with_overlay(cfg, {"simulation": {"reference": str(reference_csv)}})
                result = run_config(cfg, seed)
            except InputError as err:
                problems[name] = str(err)
                continue
            case_out = Path(out) / name
            case_out.mkdir(parents=True, exist_ok=True)
            cfg.dump(case_out / "config.yaml")
            summaries[name] = write_run(case_out, result, title)
            if name.startswith("case3"):
                servo1[title] = (result.desired.t, servo_signals(result, 0))
    if len(servo1) == 2:
        (t, _), *_ = servo1.values()
        signals = {title: run for title, (_, run) in servo1.items()}
        plots.servo_response(t, signals, Path(out) / "case3_servo1.png", servo=1)
    write_report(out, summaries, problems, plant or "each case's own")
    write_json(Path(out) / "summary.json", {"cases": summaries, "not_run": problems})
    report_page.write(out)
    return summaries, problems
