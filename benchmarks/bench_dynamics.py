"""Throughput of the analytic dynamics and of the MJX plant, compile time apart from run time.

    /work/venv/bin/python benchmarks/bench_dynamics.py [--config C] [--batch 10000]
        [--mjx-batches 1 256] [--mjx-steps 20] [--solver cg|newton]

Prints a table: per row the compile time, the best of `--repeats` run times, and the rate.
"""

import argparse
import time
from collections.abc import Callable

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from hexjax.config import convert, load_config
from hexjax.mechanism import dynamics as D
from hexjax.mjx import plant as P

SOLVERS = {"cg": mujoco.mjtSolver.mjSOL_CG, "newton": mujoco.mjtSolver.mjSOL_NEWTON}


def measure(fn: Callable, *args, repeats: int) -> tuple[float, float]:
    """(compile s, best run s) of `jax.jit(fn)(*args)`, each run to `block_until_ready`."""
    start = time.perf_counter()
    compiled = jax.jit(fn).lower(*args).compile()
    compile_s = time.perf_counter() - start
    jax.block_until_ready(compiled(*args))  # warm-up
    runs = []
    for _ in range(repeats):
        start = time.perf_counter()
        jax.block_until_ready(compiled(*args))
        runs.append(time.perf_counter() - start)
    return compile_s, min(runs)


def random_states(batch: int, seed: int = 0) -> tuple[jax.Array, ...]:
    """(batch, 6) poses (±20 mm, ±3°), velocities and accelerations."""
    rng = np.random.default_rng(seed)
    scale = np.array([0.02, 0.02, 0.02, 0.05, 0.05, 0.05])
    return tuple(jnp.asarray(rng.uniform(-1, 1, (batch, 6)) * scale * k) for k in (1, 10, 100))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/thesis.yaml")
    parser.add_argument("--batch", type=int, default=10_000)
    parser.add_argument("--mjx-batches", type=int, nargs="+", default=[1, 256])
    parser.add_argument("--mjx-steps", type=int, default=20)
    parser.add_argument("--solver", choices=sorted(SOLVERS), default="cg")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    jax.config.update("jax_enable_x64", True)

    config = load_config(args.config)
    model = convert.model(config)
    rows = []

    poses, vel, acc = random_states(args.batch)
    for fn in (D.inverse_dynamics, D.forward_dynamics):
        name = fn.__name__
        batched = jax.vmap(fn, (None, 0, 0, 0))
        compile_s, run_s = measure(batched, model, poses, vel, acc, repeats=args.repeats)
        rows.append((f"{name}, vmap {args.batch}", compile_s, run_s, args.batch / run_s, "eval/s"))

    plant = P.make_hexapod(model, config.servo.torque_limit, solver=SOLVERS[args.solver])
    tau = D.inverse_dynamics(model, jnp.zeros(6), jnp.zeros(6), jnp.zeros(6))

    def rollout(data, tau):
        step = lambda d, _: (P.step(plant, d, tau), None)
        return jax.lax.scan(step, data, None, length=args.mjx_steps)[0].qpos

    for batch in args.mjx_batches:
        data = jax.vmap(lambda _: P.init_data(plant))(jnp.arange(batch))
        taus = jnp.broadcast_to(tau, (batch, 6))
        compile_s, run_s = measure(jax.vmap(rollout), data, taus, repeats=args.repeats)
        rate = batch * args.mjx_steps / run_s
        name = f"MJX step ({args.solver}), batch {batch}"
        rows.append((name, compile_s, run_s, rate, "env-step/s"))

    device = jax.devices()[0].platform.upper()
    print(f"{device}, jax {jax.__version__}, mujoco {mujoco.__version__}")
    print(f"{'what':<36} {'compile s':>10} {'run s':>10} {'rate':>12}")
    for name, compile_s, run_s, rate, unit in rows:
        print(f"{name:<36} {compile_s:>10.2f} {run_s:>10.4f} {rate:>12.3g} {unit}")


if __name__ == "__main__":
    main()
