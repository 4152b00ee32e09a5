"""Closed-loop simulation: a controller on a plant, one `lax.scan` over the run (SPEC §7).

Each control step (1 ms, thesis: Simulink ode4): read the plant, pass the reading through the
crank encoders (quantisation, noise), compute the controller's torque, saturate it at the
servo's torque limit, and advance the plant by one step under it plus the disturbance
`τ_d(t) = A sin(2π t / T)` on every servo (added to the actuator torque, as thesis Case 1).
Plants: the analytic model (RK4, `hexjax.integrate`; mismatched by a config's `simulation.plant`
section) or the MJX model (`hexjax.mjx_plant`, its own integrator at the same step).

Divergence: the scan carries a flag. A step whose crank error exceeds the bound, whose torque
is not finite, or whose next state is not finite or leaves the reachable set, marks the run
diverged at that time; from then on the plant and controller states are frozen (`jnp.where`),
so a diverged run ends with the last healthy state, never with NaN, and reports the time.

`closed_loop` is one pure function of one run: jit it, vmap it over parameter sets or keys,
differentiate it in the controller's params. The rest of the module is the job around it:
config → plant, controller, reference → run → summary, `trajectory.csv`, figures, report.
"""

import dataclasses
import functools
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import yaml
from mujoco import mjx

from hexjax import control, integrate, kinematics, mjx_plant, plots, reference
from hexjax.config import Config, ConfigError, load_config, parse_config
from hexjax.dynamics import Model, build_model
from hexjax.runs import write_json

__all__ = [
    "CASE_TABLES",
    "Plant",
    "PlantReading",
    "Rollout",
    "RunResult",
    "Scenario",
    "Trace",
    "analytic_plant",
    "build_reference",
    "closed_loop",
    "load_case",
    "mjx_plant_of",
    "mjx_qvel_at",
    "run_config",
    "scenario_from_config",
    "summarize",
    "trajectory_table",
    "write_report",
    "write_run",
]


class PlantReading(NamedTuple):
    """What the plant's sensors read at one instant.

    Attributes:
      pose: (6,) plate pose as a 6-DOF body sensor reads it, SI.
      q: (6,) crank angles, rad.
      q_dot: (6,) crank speeds, rad/s.
      healthy: () bool, state finite and every leg within reach.
    """

    pose: jax.Array
    q: jax.Array
    q_dot: jax.Array
    healthy: jax.Array


class Plant(NamedTuple):
    """A plant as pure functions of its state (an `integrate.State` or an `mjx.Data`).

    Attributes:
      init: (pose (6,), pose_dot (6,)) -> state.
      step: (state, tau (6,) N·m, tau_dist (6,) N·m, dt s) -> state one step later.
      read: state -> `PlantReading`.
    """

    init: Callable[[jax.Array, jax.Array], Any]
    step: Callable[[Any, jax.Array, jax.Array, float], Any]
    read: Callable[[Any], PlantReading]


def analytic_plant(model: Model) -> Plant:
    """The analytic model of `hexjax.dynamics` integrated by RK4; starts at the given state."""
    geom = model.geometry

    def read(state):
        q, q_dot = jax.jvp(
            lambda x: kinematics.inverse_kinematics(geom, x), (state.pose,), (state.pose_dot,)
        )
        healthy = jnp.all(jnp.isfinite(q_dot)) & jnp.all(kinematics.ik_margin(geom, state.pose) > 0)
        return PlantReading(state.pose, q, q_dot, healthy)

    return Plant(
        init=integrate.State,
        step=lambda state, tau, tau_dist, dt: integrate.step(model, state, tau, dt, tau_dist),
        read=read,
    )


def _quat_rate_to_local_omega(quat: jax.Array, quat_dot: jax.Array) -> jax.Array:
    """(3,) angular velocity in the rotated frame, `2 vec(q* ⊗ q̇)`, of a unit quaternion (4,)."""
    w, v, w_dot, v_dot = quat[0], quat[1:], quat_dot[0], quat_dot[1:]
    return 2 * (w * v_dot - w_dot * v - jnp.cross(v, v_dot))


def mjx_qvel_at(plant: mjx_plant.Plant, pose: jax.Array, pose_dot: jax.Array) -> jax.Array:
    """(nv,) generalized velocity of the mechanism moving through `pose` at `pose_dot` (6,).

    The time derivative of `mjx_plant.qpos_at_pose` (forward mode), mapped to MuJoCo's
    velocities: hinge rates as they are, free-joint linear velocity in the world frame, and
    ball- and free-joint angular velocities in the joint's local frame.
    """
    qpos, qpos_dot = jax.jvp(lambda x: mjx_plant.qpos_at_pose(plant, x), (pose,), (pose_dot,))
    m = plant.mj_model
    free, ball = int(mujoco.mjtJoint.mjJNT_FREE), int(mujoco.mjtJoint.mjJNT_BALL)
    qvel = jnp.zeros(m.nv, qpos.dtype)
    for joint in range(m.njnt):
        a, d, kind = int(m.jnt_qposadr[joint]), int(m.jnt_dofadr[joint]), int(m.jnt_type[joint])
        if kind == free:
            qvel = qvel.at[d : d + 3].set(qpos_dot[a : a + 3])
            a, d = a + 3, d + 3
        if kind in (free, ball):
            omega = _quat_rate_to_local_omega(qpos[a : a + 4], qpos_dot[a : a + 4])
            qvel = qvel.at[d : d + 3].set(omega)
        else:
            qvel = qvel.at[d].set(qpos_dot[a])
    return qvel


def mjx_plant_of(plant: mjx_plant.Plant) -> Plant:
    """The MJX plant; starts at the given pose and velocity, every loop closed.

    The step is MuJoCo's (`plant.model.opt.timestep`, its integrator): it must equal the
    control step. The disturbance enters as generalized force on the crank hinges.
    """
    dofs = np.array(plant.crank_dof)

    def init(pose, pose_dot):
        data = mjx_plant.init_data(plant, pose)
        data = data.replace(qvel=mjx_qvel_at(plant, pose, pose_dot).astype(data.qvel.dtype))
        with jax.numpy_rank_promotion("allow"):  # as `mjx_plant`: MJX relies on it
            return mjx.forward(plant.model, data)

    def step(data, tau, tau_dist, dt):
        del dt  # the model's own time step
        applied = data.qfrc_applied.at[dofs].set(tau_dist)
        return mjx_plant.step(plant, data.replace(qfrc_applied=applied), tau)

    def read(data):
        pose = mjx_plant.plate_pose(plant, data)
        q, q_dot = mjx_plant.crank_state(plant, data)
        finite = jnp.all(jnp.isfinite(data.qpos)) & jnp.all(jnp.isfinite(data.qvel))
        healthy = finite & jnp.all(kinematics.ik_margin(plant.geometry, pose) > 0)
        return PlantReading(pose, q, q_dot, healthy)

    return Plant(init=init, step=step, read=read)


class Scenario(NamedTuple):
    """Conditions of a run besides plant and controller; every field a () array leaf, SI.

    Attributes:
      torque_limit: servo saturation, N·m.
      disturbance_amplitude: A of τ_d = A sin(2π t / T) on every servo, N·m.
      disturbance_period: T, s.
      encoder_resolution: angle quantisation step, rad; 0 for none.
      encoder_noise: σ of Gaussian noise on the angles, rad.
      speed_noise: σ of Gaussian noise on the speeds, rad/s.
      divergence_error: crank error |q_e| beyond which the run counts as diverged, rad.
    """

    torque_limit: jax.Array
    disturbance_amplitude: jax.Array
    disturbance_period: jax.Array
    encoder_resolution: jax.Array
    encoder_noise: jax.Array
    speed_noise: jax.Array
    divergence_error: jax.Array


def scenario_from_config(config: Config) -> Scenario:
    """The `Scenario` of a config's `servo` and `simulation` sections."""
    sim = config.simulation
    values = dict(
        torque_limit=config.servo.torque_limit,
        disturbance_amplitude=sim.disturbance_amplitude,
        disturbance_period=sim.disturbance_period,
        encoder_resolution=sim.encoder_resolution,
        encoder_noise=sim.encoder_noise,
        speed_noise=sim.speed_noise,
        divergence_error=sim.divergence_error,
    )
    return Scenario(**{k: jnp.asarray(v, dtype=float) for k, v in values.items()})


def disturbance(scenario: Scenario, t: jax.Array) -> jax.Array:
    """(6,) τ_d(t) = A sin(2π t / T) on every servo, N·m."""
    value = scenario.disturbance_amplitude * jnp.sin(2 * jnp.pi * t / scenario.disturbance_period)
    return jnp.full(control.N_JOINTS, value)


def encoders(scenario: Scenario, reading: PlantReading, noise: jax.Array) -> control.Measurement:
    """The controller's measurement: angles quantised, angles and speeds with noise.

    Args:
      scenario: sensor resolution and noise levels.
      reading: the plant's state.
      noise: (2, 6) standard normal draws, for the angles and the speeds.
    """
    resolution = scenario.encoder_resolution
    step = jnp.where(resolution > 0, resolution, 1.0)
    q = jnp.where(resolution > 0, step * jnp.round(reading.q / step), reading.q)
    return control.Measurement(
        q=q + scenario.encoder_noise * noise[0],
        q_dot=reading.q_dot + scenario.speed_noise * noise[1],
    )


class Trace(NamedTuple):
    """One run sampled at the control steps t_k = k dt (leading axis N).

    Attributes:
      pose: (N, 6) plate pose read at t_k, SI.
      q: (N, 6) crank angles, rad.
      q_dot: (N, 6) crank speeds, rad/s.
      tau: (N, 6) torque applied over [t_k, t_k + dt) (saturated), N·m.
      kp: (N, 6) diagonal of K_p(t_k), N·m/rad (zeros without an adaptive term).
      kd: (N, 6) diagonal of K_d(t_k), N·m·s/rad.
    """

    pose: jax.Array
    q: jax.Array
    q_dot: jax.Array
    tau: jax.Array
    kp: jax.Array
    kd: jax.Array


class Rollout(NamedTuple):
    """A closed-loop run.

    Attributes:
      trace: the `Trace`; after divergence it repeats the last healthy state.
      diverged: () bool.
      diverged_step: () int, the step k at which it diverged; N if it did not.
    """

    trace: Trace
    diverged: jax.Array
    diverged_step: jax.Array


def closed_loop(
    plant: Plant,
    controller: control.Controller,
    params: Any,
    desired: reference.Reference,
    scenario: Scenario,
    key: jax.Array,
    dt: float,
) -> Rollout:
    """Run a controller on a plant along a desired motion, as one `lax.scan`.

    The plant starts at the desired pose and velocity of t = 0.

    Args:
      plant: the plant.
      controller: the controller.
      params: its params pytree.
      desired: the `Reference` at the N control steps.
      scenario: disturbance, sensors, saturation, divergence bound.
      key: PRNG key of the sensor noise.
      dt: control step, s.

    Returns:
      the `Rollout`.
    """
    num_steps = desired.time.shape[0]
    state = plant.init(desired.pose[0], desired.pose_dot[0])
    carry = (state, plant.read(state), controller.init(params), jnp.asarray(False), num_steps)

    def body(carry, inputs):
        state, reading, ctrl_state, diverged, diverged_step = carry
        target, k, noise = inputs
        measurement = encoders(scenario, reading, noise)
        tau, ctrl_next = controller.update(params, ctrl_state, measurement, target, dt)
        tau = jnp.clip(tau, -scenario.torque_limit, scenario.torque_limit)
        state_next = plant.step(state, tau, disturbance(scenario, k * dt), dt)
        reading_next = plant.read(state_next)
        error = jnp.max(jnp.abs(kinematics.wrap_angle(target.reference.q - reading.q)))
        failed = (
            (error > scenario.divergence_error)
            | ~jnp.all(jnp.isfinite(tau))
            | ~reading_next.healthy
        )
        stop = diverged | failed
        keep = functools.partial(jax.tree.map, lambda new, old: jnp.where(stop, old, new))
        diverged_step = jnp.where(failed & ~diverged, k, diverged_step)
        kp, kd = control.gain_diagonals(ctrl_state)
        out = Trace(reading.pose, reading.q, reading.q_dot, tau, kp, kd)
        carry = (
            keep(state_next, state),
            keep(reading_next, reading),
            keep(ctrl_next, ctrl_state),
            stop,
            diverged_step,
        )
        return carry, out

    targets = controller.targets(desired)
    noise = jax.random.normal(key, (num_steps, 2, control.N_JOINTS), dtype=desired.q.dtype)
    inputs = (targets, jnp.arange(num_steps), noise)
    (_, _, _, diverged, diverged_step), trace = jax.lax.scan(body, carry, inputs)
    return Rollout(trace, diverged, diverged_step)


# --- The job: config in, run directory out. ------------------------------------------------


@functools.partial(jax.jit, static_argnames=("plant_kind", "controller_kind", "switching", "dt"))
def _rollout(
    plant_arg,
    nominal,
    params,
    desired,
    scenario,
    key,
    *,
    plant_kind,
    controller_kind,
    switching,
    dt,
):
    """`closed_loop` jitted with plant and nominal model as arguments, so runs share a compile."""
    plant = analytic_plant(plant_arg) if plant_kind == "analytic" else mjx_plant_of(plant_arg)
    controller = control.make_controller(nominal, controller_kind, switching)
    return closed_loop(plant, controller, params, desired, scenario, key, dt)


def plant_config(config: Config) -> Config:
    """The config of the simulated plant: the plate mass scaled and the payload added."""
    spec = config.simulation.plant
    mass = config.inertia.platform_mass * spec.platform_mass_scale + spec.payload_mass
    return config.model_copy(
        update={"inertia": config.inertia.model_copy(update={"platform_mass": mass})}
    )


def build_reference(config: Config) -> reference.Reference:
    """The desired motion of a run, checked for reach: the config's `simulation.reference`.

    "thesis" is the Chapter 5.2 test path (amplitudes × `reference_scale`); anything else a
    CSV of poses, interpolated and held at its last pose; the run lasts the config's duration
    or the CSV's, whichever is longer.

    Raises:
      FileNotFoundError: the CSV is missing (for case 4: it needs `hexjax plan` output).
      kinematics.UnreachablePoseError: the path leaves the reachable workspace.
    """
    sim = config.simulation
    dt = sim.time_step
    if sim.reference == "thesis":
        times = jnp.arange(round(sim.duration / dt)) * dt
        path_at = lambda t: reference.thesis_test_path(t, sim.reference_scale)
        poses = reference.sample_path(path_at, times)
    else:
        path = Path(sim.reference)
        if not path.exists():
            raise FileNotFoundError(
                f"reference {path} does not exist: a planned path needs `hexjax plan` output "
                "(its trajectory.csv), or pass --reference CSV with columns t, x, y, z, roll, "
                "pitch, yaw (SI)"
            )
        sample_times, sample_poses = reference.read_pose_csv(path)
        end = max(sim.duration, float(sample_times[-1] - sample_times[0]))
        times = sample_times[0] + np.arange(round(end / dt)) * dt
        poses = reference.interpolate_poses(sample_times, sample_poses, times)
    geom = config.geometry
    desired = reference.joint_reference(geom, jnp.asarray(times), *map(jnp.asarray, poses))
    reference.check_reachable(geom, desired)
    return desired


def load_case(path: str | Path, config: str | Path | None = None) -> Config:
    """A case: an overlay YAML deep-merged onto a base config.

    The case file names its base with `base:` (a path relative to the case file) and holds
    any config sections to override (`control`, `simulation`, `friction`, …); `config`, if
    given, replaces the base.

    Raises:
      ConfigError: unreadable file or invalid merged config.
    """
    path = Path(path)
    overlay = _read_yaml(path) or {}
    if config is None and "base" not in overlay:
        raise ConfigError(f"case {path}: no `base:` config named, and none given")
    base = _read_yaml(Path(config) if config is not None else path.parent / overlay["base"])
    overlay.pop("base", None)
    overlay.pop("title", None)
    return parse_config(_merge(base, overlay))


def case_title(path: str | Path) -> str:
    """The `title:` of a case file, or its name."""
    return (_read_yaml(path) or {}).get("title", Path(path).stem)


def _read_yaml(path: str | Path) -> Any:
    try:
        return yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as err:
        raise ConfigError(f"cannot read {path}: {err}") from None


def _merge(base: dict, overlay: dict) -> dict:
    out = dict(base)
    for key, value in overlay.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


CASE_DIR = Path("configs/cases")


def case_path(case: str | Path) -> Path:
    """A case file: `case` itself if it is a file, else `configs/cases/<case>.yaml`."""
    path = Path(case)
    return path if path.is_file() else CASE_DIR / f"{case}.yaml"


def configure(
    config: str | Path,
    *,
    case: str | Path | None = None,
    reference_csv: str | Path | None = None,
    controller_params: str | Path | None = None,
    plant: str | None = None,
) -> tuple[Config, str]:
    """The config of one run, and its title: a base config, a case on it, then overrides.

    Args:
      config: base config YAML.
      case: case name or file (see `load_case`); none: the base config as it is.
      reference_csv: a pose CSV to track instead of the case's path.
      controller_params: YAML file of a `control:` section overriding the controller's
        parameters (as the tuning job writes them).
      plant: "analytic" or "mjx", instead of the case's plant.

    Raises:
      ConfigError: unreadable files or an invalid result.
    """
    if case is None:
        cfg, title = load_config(config), "ASMC, nominal analytic plant"
    else:
        cfg, title = load_case(case_path(case), config), case_title(case_path(case))
    overlay: dict[str, Any] = {}
    if controller_params is not None:
        params = _read_yaml(controller_params)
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
    if overlay:
        cfg = parse_config(_merge(cfg.to_yaml_dict(), overlay))
    return cfg, title


@dataclasses.dataclass(frozen=True)
class RunResult:
    """A finished run, in numpy.

    Attributes:
      desired: the `Reference` (numpy leaves).
      rollout: the `Rollout` (numpy leaves).
      dt: control step, s.
      summary: the `summarize` dict.
      compile_s: seconds spent compiling (0 when the compiled run was cached).
      run_s: seconds of the compiled run.
    """

    desired: reference.Reference
    rollout: Rollout
    dt: float
    summary: dict
    compile_s: float
    run_s: float


def run_config(config: Config, seed: int = 0) -> RunResult:
    """Simulate what a config describes: its controller on its plant along its reference."""
    sim = config.simulation
    desired = build_reference(config)
    plant_cfg = plant_config(config)
    if sim.plant.kind == "mjx":
        plant_arg = mjx_plant.make_plant(plant_cfg, timestep=sim.time_step)
    else:
        plant_arg = build_model(plant_cfg)
    args = (
        plant_arg,
        build_model(config),
        control.params_from_config(config.control),
        desired,
        scenario_from_config(config),
        jax.random.PRNGKey(seed),
    )
    static = dict(
        plant_kind=sim.plant.kind,
        controller_kind=config.control.controller,
        switching=config.control.switching,
        dt=sim.time_step,
    )
    start = time.perf_counter()
    compiled = _rollout.lower(*args, **static).compile()
    compile_s = time.perf_counter() - start
    start = time.perf_counter()
    rollout = jax.block_until_ready(compiled(*args))
    run_s = time.perf_counter() - start
    desired, rollout = jax.tree.map(np.asarray, (desired, rollout))
    return RunResult(
        desired,
        rollout,
        sim.time_step,
        summarize(desired, rollout, sim.time_step),
        compile_s,
        run_s,
    )


# --- Metrics and outputs (numpy). ------------------------------------------------------------

AXIS_KEYS = ("x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg")
_DISPLAY = np.array([1e3, 1e3, 1e3, 180 / np.pi, 180 / np.pi, 180 / np.pi])  # SI → mm, deg


def pose_errors(desired_pose: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """(N, 6) plant pose minus desired pose in mm and deg, angles wrapped to (−180°, 180°]."""
    error = np.asarray(pose) - np.asarray(desired_pose)
    error[:, 3:] = np.angle(np.exp(1j * error[:, 3:]))
    return error * _DISPLAY


def summarize(desired: reference.Reference, rollout: Rollout, dt: float) -> dict:
    """Figures of a run over its healthy steps (those before divergence).

    Returns:
      dict with `rmse` and `max_error` (each `{x_mm, …, yaw_deg}`, plate pose against the
      desired pose), `chattering` (total variation of τ per second summed over servos, N·m/s),
      `max_abs_torque_Nm`, `diverged`, `diverged_at_s` (None if not), `duration_s`.
    """
    steps = max(int(rollout.diverged_step), 1)
    errors = pose_errors(desired.pose[:steps], rollout.trace.pose[:steps])
    tau = np.asarray(rollout.trace.tau[:steps])
    return {
        "rmse": dict(zip(AXIS_KEYS, np.sqrt(np.mean(errors**2, axis=0)).tolist(), strict=True)),
        "max_error": dict(zip(AXIS_KEYS, np.max(np.abs(errors), axis=0).tolist(), strict=True)),
        "chattering": float(np.sum(np.abs(np.diff(tau, axis=0))) / (steps * dt)),
        "max_abs_torque_Nm": float(np.max(np.abs(tau))),
        "diverged": bool(rollout.diverged),
        "diverged_at_s": float(steps * dt) if rollout.diverged else None,
        "duration_s": float(np.asarray(desired.time).shape[0] * dt),
    }


def trajectory_table(
    desired: reference.Reference, rollout: Rollout
) -> tuple[list[str], np.ndarray]:
    """Columns and (N, 49) rows of `trajectory.csv` (SI): time, desired and plant pose,
    desired and plant crank angles, torques, adaptive gain diagonals."""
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
    )
    trace = rollout.trace
    columns = [
        np.asarray(desired.time)[:, None],
        desired.pose,
        trace.pose,
        desired.q,
        trace.q,
        trace.tau,
        trace.kp,
        trace.kd,
    ]
    return header, np.concatenate([np.asarray(c) for c in columns], axis=1)


def write_run(out: Path, result: RunResult, title: str) -> dict:
    """Write `summary.json`, `trajectory.csv` and the figures of a run; return the summary."""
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
    t, trace, desired = result.desired.time, result.rollout.trace, result.desired
    plots.path_3d(desired.pose[:, :3], trace.pose[:, :3], out / "path_3d.png", title)
    plots.pose_tracking(t, desired.pose, trace.pose, out / "pose_tracking.png", title)
    plots.joint_tracking(t, desired.q, trace.q, out / "joints.png", title)
    plots.servo_response(t, {title: _servo_signals(result, 0)}, out / "servo1.png", servo=1)
    plots.adaptive_gains(t, trace.kp, trace.kd, out / "gains.png", title)
    return summary


def _servo_signals(result: RunResult, servo: int) -> tuple[np.ndarray, ...]:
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


def run_cases(
    config: str | Path,
    out: Path,
    *,
    plant: str | None = None,
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
) -> tuple[dict[str, dict], dict[str, str]]:
    """Run every case of `CASE_TABLES` into `out/<case>/`, then write `out/report.md`.

    A case that cannot run (case 4 without `hexjax plan` output, a path out of reach) is
    reported, not fatal.

    Args:
      config: base config YAML of every case.
      out: report folder.
      plant: "analytic" or "mjx" for every case; none: each case's own.
      seed: sensor-noise seed.
      progress: called with each case name before it runs.

    Returns:
      case name -> summary of those that ran, and case name -> why the others did not.
    """
    summaries, problems, servo1 = {}, {}, {}
    for _, names, _ in CASE_TABLES:
        for name in names:
            if progress is not None:
                progress(name)
            try:
                cfg, title = configure(config, case=name, plant=plant)
                result = run_config(cfg, seed)
            except (FileNotFoundError, kinematics.UnreachablePoseError) as err:
                problems[name] = str(err)
                continue
            case_out = Path(out) / name
            case_out.mkdir(parents=True, exist_ok=True)
            cfg.dump(case_out / "config.yaml")
            summaries[name] = write_run(case_out, result, title)
            if name.startswith("case3"):
                servo1[title] = (result.desired.time, _servo_signals(result, 0))
    if len(servo1) == 2:
        (t, _), *_ = servo1.values()
        signals = {title: run for title, (_, run) in servo1.items()}
        plots.servo_response(t, signals, Path(out) / "case3_servo1.png", servo=1)
    write_report(out, summaries, problems, plant or "each case's own")
    write_json(Path(out) / "summary.json", {"cases": summaries, "not_run": problems})
    return summaries, problems
