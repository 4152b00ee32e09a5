"""The MJX plant's two implementations against the analytic plant, and their time on a batch.

Runs the config's ASMC closed loop on the analytic plant (the closed-form dynamics, RK4) and on
the MJX plant through each implementation named (`--impls`: MJX's JAX pipeline, MuJoCo Warp),
from the same reference, and prints how far each MJX run's plate pose strays from the analytic
run's, in mm and degrees, over `--duration` seconds; then times `--batch` rollouts of the
config's own duration on each implementation (vmapped, compile apart, one timed run).

    python benchmarks/mjx_impls.py [--config C] [--impls jax,warp] [--duration 1] [--batch 256]

Warp needs an NVIDIA GPU and the `warp-lang` wheel MJX pins (`pip install "mujoco-mjx[warp]"`).
Writes nothing; prints a table, and JSON with `--json FILE`.
"""

import argparse
import json
import time

import jax
import numpy as np

from hexjax.config import convert, load_config, with_overlay
from hexjax.control import closed_loop
from hexjax.jobs import simulate as simulate_job
from hexjax.mjx import plant as mjx_plant


def _runner(plant, config):
    """``run(desired, key)``: the config's closed loop on ``plant``."""
    controller = convert.controller(config)
    params = convert.controller_params(config.control)
    scenario, dt = convert.scenario(config), config.simulation.time_step

    def run(desired, key):
        return closed_loop.closed_loop(plant, controller, params, desired, scenario, key, dt)

    return run


def _mjx_plant(config, impl):
    model = convert.plant_model(config)
    hexapod = mjx_plant.make_hexapod(
        model, config.servo.torque_limit, timestep=config.simulation.time_step, impl=impl
    )
    return mjx_plant.closed_loop_plant(hexapod)


def _deviation(rollout, reference) -> dict:
    """Worst plate-pose difference of ``rollout`` from ``reference``: position mm, angles deg."""
    delta = np.abs(np.asarray(rollout.trace.pose, np.float64) - np.asarray(reference.trace.pose))
    return {
        "position_mm": float(delta[:, :3].max() * 1e3),
        "angle_deg": float(np.degrees(delta[:, 3:].max())),
        "diverged": bool(rollout.diverged),
    }


def _batch_seconds(plant, config, batch: int) -> dict:
    """Compile and run seconds of ``batch`` vmapped rollouts of the config's duration."""
    desired = simulate_job.build_reference(config)
    run = _runner(plant, config)
    keys = jax.random.split(jax.random.key(0), batch)  # each rollout its sensors' own noise
    batched = jax.jit(jax.vmap(lambda key: run(desired, key).trace.pose[-1]))
    start = time.perf_counter()
    compiled = batched.lower(keys).compile()
    compile_s = time.perf_counter() - start
    start = time.perf_counter()
    jax.block_until_ready(compiled(keys))
    return {
        "batch": batch,
        "steps": int(desired.t.shape[0]),
        "compile_s": compile_s,
        "run_s": time.perf_counter() - start,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/thesis.yaml")
    parser.add_argument("--impls", default="jax,warp")
    parser.add_argument("--duration", type=float, default=1.0, help="s, of the comparison")
    parser.add_argument("--batch", type=int, default=256, help="rollouts timed; 0: none")
    parser.add_argument("--json")
    args = parser.parse_args()
    jax.config.update("jax_enable_x64", True)
    config = load_config(args.config)
    short = with_overlay(config, {"simulation": {"duration_s": args.duration}})
    desired = simulate_job.build_reference(short)
    key = jax.random.key(0)
    analytic_plant = closed_loop.analytic_plant(convert.plant_model(short))
    analytic = jax.jit(_runner(analytic_plant, short))(desired, key)
    results = {"device": str(jax.devices()[0].device_kind), "duration_s": args.duration}
    for impl in args.impls.split(","):
        plant = _mjx_plant(config, impl)
        results[impl] = _deviation(jax.jit(_runner(plant, short))(desired, key), analytic)
        print(impl, json.dumps(results[impl]), flush=True)
        if args.batch:
            results[impl] |= _batch_seconds(plant, config, args.batch)
            print(impl, json.dumps(results[impl]), flush=True)
    if args.json:
        with open(args.json, "w") as file:
            json.dump(results, file, indent=1)


if __name__ == "__main__":
    main()
