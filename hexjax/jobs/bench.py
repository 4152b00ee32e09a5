"""The jobs behind `hexjax bench`: each measures one of hexjax's programs on this device.

Every benchmark returns its summary (what `summary.json` holds): the sizes, and under
``programs`` one entry per compiled program (`hexjax.runtime.measure.Measurement.summary`): compile
seconds apart from run seconds (median and best of the timed runs), what one run does
(``count`` of a ``unit``: poses, samples, closed-loop steps) and its rate, XLA's cost of one
unit and the achieved FLOP/s and bytes/s. XLA counts a loop body once (`hexjax.runtime.measure`), so
the cost of a unit is taken from a program without the loop:

- ``kinematics``: IK, IK margins and the 6×6 Jacobian of a batch of poses, and the Newton FK
  of their crank angles (its Newton loop counted once: a lower bound).
- ``plan``: one batch of the planner's candidate evaluation (the cost of a trajectory sample:
  its cost over ``batch × n_samples``), and the whole MOPSO run (initial swarm and every
  iteration as one program), whose FLOPs are its samples times that cost.
- ``simulate``: a batch of closed-loop rollouts over switching gains (10 s at 1 kHz on the
  config), the batch as lanes on the closed-form plant (`hexjax.control.batched_loop`) or
  vmapped on the autodiff plant, its reference; the cost of a closed-loop step from the same
  batch over one step.
- ``tune``: one tuning step of the config's training batch: the loss forward and its
  gradient (the config's mode).
- ``sweep``: planning problems on a grid of targets as one batched MOPSO program (the whole
  run, vmapped over problems) against the same program on one of them, and one swarm
  evaluation of every problem at once (the cost of a candidate).
- ``peaks``: the device's measured ceilings (`hexjax.runtime.measure.peaks`).
- ``precision``: float32 against float64 (`hexjax.jobs.bench_precision`).
"""

import dataclasses
import math
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from hexjax.config import Config, convert, with_overlay
from hexjax.control import batched_loop, closed_loop
from hexjax.errors import InputError, UnreachablePoseError
from hexjax.files.runs import environment
from hexjax.jobs import plan_problem
from hexjax.jobs import simulate as simulate_job
from hexjax.jobs import tune as tune_job
from hexjax.mechanism import kinematics
from hexjax.mjx import plant as mjx_plant
from hexjax.moo import mopso
from hexjax.runtime import measure

__all__ = ["header", "kinematics_bench", "peaks", "plan", "simulate", "sweep", "tune"]

# Poses of the kinematics benchmark: uniform within ± these (m, rad) about home.
POSE_SPREAD = np.array([0.05, 0.05, 0.03, 0.1, 0.1, 0.1])
# Switching gains of the simulate benchmark's rollouts, spread geometrically (N·m).
SWITCHING_GAINS = (0.03, 3.0)


def header(name: str, dtype: str | None = None, **sizes) -> dict[str, Any]:
    """The head of a benchmark's summary: its name, float type (``dtype``, default this
    process's), the environment and device count, and its ``sizes``."""
    return {
        "benchmark": name,
        "dtype": dtype or ("float64" if jax.config.jax_enable_x64 else "float32"),
        **environment(),
        "devices": jax.device_count(),
        "sizes": sizes,
    }


def kinematics_bench(
    config: Config,
    poses: int,
    *,
    fk: bool = True,
    repeats: int = 3,
    seed: int = 0,
    profile_dir=None,
) -> dict:
    """IK + margins + Jacobian of ``poses`` random poses, and (``fk``) the FK of their crank
    angles."""
    geom = convert.geometry(config)
    rng = np.random.default_rng(seed)
    x = jnp.asarray(rng.uniform(-1, 1, (poses, 6)) * POSE_SPREAD)

    def inverse(x):
        one = lambda p: (
            kinematics.inverse_kinematics(geom, p),
            kinematics.ik_margin(geom, p),
            kinematics.jacobian(geom, p),
        )
        return jax.vmap(one)(x)

    def forward(q):
        return jax.vmap(lambda q: kinematics.forward_kinematics(geom, q)[0])(q)

    ik, (q, _, _) = measure.measure(inverse, x, repeats=repeats, profile_dir=profile_dir)
    summary = header("kinematics", poses=poses)
    summary["programs"] = {"IK, margins, Jacobian": ik.summary(poses, "pose")}
    if fk:
        newton, pose = measure.measure(forward, q, repeats=repeats)
        summary["programs"]["FK (Newton)"] = newton.summary(poses, "pose")
        summary["fk_max_error"] = float(jnp.max(jnp.abs(pose - x)))
    return summary


def _plan_config(config: Config, particles, iterations, samples, evaluation_batch) -> Config:
    overlay = {"n_samples": samples}
    if evaluation_batch is not None:
        overlay["evaluation_batch"] = evaluation_batch
    config = with_overlay(config, {"planner": overlay})
    return plan_problem.with_overrides(config, n_particles=particles, n_iterations=iterations)


def _mopso_run(spec, particles: int, iterations: int):
    """``run(problem, key)``: one MOPSO run of the planner section ``spec``'s settings (initial
    swarm and every iteration in one scan) to its evaluation count, front size and the
    feasible share of its last swarm."""
    params = dataclasses.replace(convert.planner_settings(spec).mopso, n_iterations=iterations)
    sizes = mopso.Sizes(particles, spec.n_repository)

    def run(problem, key):
        state = mopso.init(problem, key, sizes, params)
        step = lambda state, _: (mopso.step(problem, params, state), None)
        state = jax.lax.scan(step, state, length=iterations)[0]
        return state.n_evaluations, jnp.sum(state.repository.valid), jnp.mean(state.swarm.cv <= 0)

    return run


def plan(
    config: Config,
    particles: int,
    iterations: int,
    samples: int,
    *,
    evaluation_batch: int | None = None,
    repeats: int = 1,
    seed: int = 0,
    profile_dir=None,
) -> dict:
    """MOPSO of ``particles × iterations`` at ``samples`` samples a trajectory on the config's
    planning problem, and one batch of its evaluation (module docstring)."""
    config = _plan_config(config, particles, iterations, samples, evaluation_batch)
    spec = config.planner
    problem = plan_problem.planning_problem(config).problem
    batch = problem.batch_size or particles
    key = jax.random.key(seed)
    candidates = jax.random.uniform(
        key, (batch, problem.lower.size), minval=problem.lower, maxval=problem.upper
    )
    batched = jax.vmap(problem.evaluate, in_axes=(None, 0))  # the problem's data traced
    evaluation, _ = measure.measure(batched, problem.data, candidates, repeats=max(repeats, 3))
    per_sample = evaluation.cost.per(batch * samples)

    run = _mopso_run(spec, particles, iterations)
    whole, (evaluations, front, feasible) = measure.measure(
        lambda key: run(problem, key), key, repeats=repeats, profile_dir=profile_dir
    )
    evaluations = int(evaluations)
    sizes_ = dict(
        particles=particles,
        iterations=iterations,
        samples=samples,
        evaluation_batch=batch,
        repository=spec.n_repository,
        fidelity=getattr(spec, "fidelity", "full"),  # planner.fidelity, where it exists
    )
    return header("plan", **sizes_) | {
        "programs": {
            f"evaluation of {batch} candidates": evaluation.summary(batch * samples, "sample"),
            "MOPSO run": whole.summary(evaluations * samples, "sample", per_sample),
        },
        "evaluations": evaluations,
        "evaluations_per_s": evaluations / whole.median_s,
        "front_size": int(front),
        "feasible_share": float(feasible),
    }


def _rollouts(config: Config, batch: int, plant_kind: str, loop: str):
    """``(fn, params, desired)``: ``fn(params, desired)`` runs the closed loops of a batch of
    controller params (switching gains spread over `SWITCHING_GAINS`) and returns each
    rollout's RMSE per axis (B, 6) and whether it diverged (B,): as lanes
    (`batched_loop.closed_loops`) or a vmapped run (``loop``)."""
    dt = config.simulation.time_step
    desired = simulate_job.build_reference(config)
    plant_model = convert.plant_model(config)
    if loop == "kernel" and jax.default_backend() != "gpu":
        raise InputError("--loop kernel: a GPU's (Pallas's interpreter on a CPU is for tests)")
    if plant_kind == "mjx":
        if loop != "vmap":
            raise InputError("--plant mjx: the MJX plant runs as a vmapped run (--loop vmap)")
        spec = config.simulation.plant
        hexapod = mjx_plant.make_hexapod(
            plant_model,
            config.servo.torque_limit,
            timestep=dt,
            integrator=spec.mjx_integrator,
            impl=spec.mjx_impl,
        )
        plant = mjx_plant.closed_loop_plant(hexapod)
    else:
        plant = closed_loop.analytic_plant(plant_model, closed_form=False)  # the reference
    controller = convert.controller(config)
    scenario, key = convert.scenario(config), jax.random.key(0)
    params = convert.controller_params(config.control)
    params = jax.tree.map(lambda x: jnp.broadcast_to(x, (batch, *x.shape)), params)
    gains = jnp.geomspace(*SWITCHING_GAINS, batch)
    sliding = params.sliding._replace(switching_gain=jnp.broadcast_to(gains[:, None], (batch, 6)))
    params = params._replace(sliding=sliding)

    def rmse(rollout, desired):
        error = rollout.trace.pose - desired.pose
        return jnp.sqrt(jnp.mean(error**2, axis=-2)), rollout.diverged

    def one(params, desired):
        return rmse(
            closed_loop.closed_loop(plant, controller, params, desired, scenario, key, dt), desired
        )

    def lanes(params, desired):
        rollouts = batched_loop.closed_loops(
            plant_model, controller, params, desired, scenario, key, dt, kernel=loop == "kernel"
        )
        return rmse(rollouts, desired)

    return (jax.vmap(one, (0, None)) if loop == "vmap" else lanes), params, desired


def simulate(
    config: Config,
    batch: int,
    plant_kind: str = "analytic",
    loop: str = "lanes",
    *,
    repeats: int = 3,
    profile_dir=None,
) -> dict:
    """``batch`` closed-loop rollouts of the config (module docstring), as ``loop`` runs them."""
    if config.control.controller != "asmc":
        raise InputError(f"control.controller = {config.control.controller!r}: bench runs asmc")
    fn, params, desired = _rollouts(config, batch, plant_kind, loop)
    steps = desired.t.shape[0]
    one_step, _ = measure.measure(fn, params, jax.tree.map(lambda a: a[:1], desired), repeats=1)
    per_step = one_step.cost.per(batch)
    rollouts, (rmse, diverged) = measure.measure(
        fn, params, desired, repeats=repeats, profile_dir=profile_dir
    )
    sizes = dict(batch=batch, steps=steps, time_step_s=config.simulation.time_step)
    return header("simulate", plant=plant_kind, loop=loop, **sizes) | {
        "programs": {
            f"{batch} rollouts ({plant_kind}, {loop})": rollouts.summary(
                batch * steps, "step", per_step
            ),
            "one step of the batch": one_step.summary(batch, "step"),
        },
        "rollouts_per_s": batch / rollouts.median_s,
        "diverged": int(jnp.sum(diverged)),
        "worst_rmse_of_the_batch": float(jnp.max(rmse)),
    }


def tune(
    config: Config, *, gradient: str | None = None, repeats: int = 3, profile_dir=None
) -> dict:
    """One tuning step of the config's training batch: the loss forward and its gradient,
    by ``gradient`` mode ("forward" or "reverse"; default the config's `tune.gradient`)."""
    if gradient is not None:
        config = with_overlay(config, {"tune": {"gradient": gradient}})
    tuning = tune_job.problem(config)
    gradient = config.tune.gradient
    initial = tuning.evaluate(tuning.theta)
    loss = lambda theta: tuning.loss_of(theta, initial)[0]
    differentiate = jax.jacfwd if gradient == "forward" else jax.grad
    forward, _ = measure.measure(loss, tuning.theta, repeats=repeats)
    grad, _ = measure.measure(
        differentiate(loss), tuning.theta, repeats=repeats, profile_dir=profile_dir
    )
    scenarios = len(tuning.titles)
    steps = round(config.tune.duration / config.simulation.time_step)
    count = scenarios * steps
    sizes = dict(scenarios=scenarios, steps=steps, parameters=int(tuning.theta.size))
    return header("tune", gradient=gradient, **sizes) | {
        "programs": {
            "loss, forward": forward.summary(count, "step", None),
            f"gradient, {gradient} mode": grad.summary(count, "step", None),
        },
        "gradient_over_forward": grad.median_s / forward.median_s,
    }


def peaks(copy_bytes: int, matmul_n: int, fma_n: int, fma_depth: int) -> dict:
    """The device's measured ceilings (`hexjax.runtime.measure.peaks`)."""
    sizes = dict(copy_bytes=copy_bytes, matmul_n=matmul_n, fma_n=fma_n, fma_depth=fma_depth)
    return header("peaks", "float64 and float32", **sizes) | {
        "peaks": measure.peaks(copy_bytes, matmul_n, fma_n, fma_depth)
    }


# Targets of the sweep benchmark: a square grid in x and y within ± this (mm) of home, at the
# config target's height and angles.
SWEEP_SPAN_MM = 100.0


def _sweep_problems(config: Config, count: int) -> tuple[list[list[float]], mopso.Problem]:
    """``count`` targets of a square grid (`SWEEP_SPAN_MM`), the first ``count`` cells of the
    smallest that holds them, row by row, and their planning problems stacked (leading axis
    ``count``)."""
    side = math.ceil(math.sqrt(count))
    axis = np.linspace(-SWEEP_SPAN_MM, SWEEP_SPAN_MM, side) if side > 1 else np.zeros(1)
    target = config.planner.target.array()
    rest = [target[2] * 1e3, *np.degrees(target[3:])]
    targets = [[float(v) for v in (x, y, *rest)] for x in axis for y in axis][:count]
    problems = []
    for pose in targets:
        try:
            planning = plan_problem.planning_problem(
                plan_problem.with_overrides(config, target_mm_deg=pose)
            )
        except UnreachablePoseError as err:
            raise InputError(f"bench sweep: target {pose} (mm, deg): {err}") from None
        problems.append(planning.problem)
    return targets, jax.tree.map(lambda *leaves: jnp.stack(leaves), *problems)


def sweep(
    config: Config,
    problems: int,
    particles: int,
    iterations: int,
    *,
    evaluation_batch: int | None = None,
    repeats: int = 1,
    seed: int = 0,
    profile_dir=None,
) -> dict:
    """``problems`` planning problems (targets on a grid, `SWEEP_SPAN_MM`) as one batched MOPSO
    program of ``particles × iterations`` each, against the same program on the first problem
    alone; and one swarm evaluation of every problem at once, the cost of a candidate."""
    overlay = {} if evaluation_batch is None else {"evaluation_batch": evaluation_batch}
    config = plan_problem.with_overrides(
        with_overlay(config, {"planner": overlay}), n_particles=particles, n_iterations=iterations
    )
    targets, stacked = _sweep_problems(config, problems)
    keys = jax.vmap(lambda s: jax.random.key_data(jax.random.key(s)))(seed + jnp.arange(problems))
    shape = (problems, particles, stacked.lower.shape[-1])
    candidates = jax.random.uniform(
        jax.random.key(seed), shape, minval=stacked.lower[:, None], maxval=stacked.upper[:, None]
    )
    # The problems' data traced: every target's problem is one program.
    one = jax.vmap(stacked.evaluate, in_axes=(None, 0))
    evaluation, _ = measure.measure(
        jax.vmap(one), stacked.data, candidates, repeats=max(repeats, 3)
    )
    per_candidate = evaluation.cost.per(problems * particles)

    runs = jax.vmap(_mopso_run(config.planner, particles, iterations))
    alone = jax.tree.map(lambda a: a[:1], (stacked, keys))
    single, (evaluations_one, _, _) = measure.measure(runs, *alone, repeats=repeats)
    batch, (evaluations, fronts, feasible) = measure.measure(
        runs, stacked, keys, repeats=repeats, profile_dir=profile_dir
    )
    total = int(jnp.sum(evaluations))
    spec = config.planner
    sizes = dict(
        problems=problems,
        particles=particles,
        iterations=iterations,
        samples=spec.n_samples,
        fidelity=spec.fidelity,
        evaluation_batch=stacked.batch_size,
        repository=spec.n_repository,
        span_mm=SWEEP_SPAN_MM,
    )
    return header("sweep", **sizes) | {
        "programs": {
            f"evaluation of {problems} x {particles} candidates": evaluation.summary(
                problems * particles, "candidate"
            ),
            f"MOPSO, {problems} problems": batch.summary(total, "candidate", per_candidate),
            "MOPSO, 1 problem": single.summary(int(evaluations_one[0]), "candidate", per_candidate),
        },
        "batch_over_one": batch.median_s / single.median_s,
        "speedup_over_sequential": problems * single.median_s / batch.median_s,
        "evaluations": total,
        "targets_mm_deg": targets,
        "front_sizes": np.asarray(fronts).tolist(),
        "feasible_share": float(jnp.mean(feasible)),
    }
