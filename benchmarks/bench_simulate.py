"""Closed-loop simulation: one 10 s run, a vmapped batch, and the thesis's case tables.

    python benchmarks/bench_simulate.py [--batch 8] [--repeats 3] [--mjx] [--cases DIR]
        [--concurrent-kernels]

1. One 10 s ASMC run (RK4 at 1 ms, 10 000 steps, the case-1 path) on the analytic plant:
   compile time (lower + compile) apart from run time (best of `--repeats`). Target ≤ 0.5 s.
2. Throughput of a vmapped batch of `--batch` rollouts over switching gains (runs/s and
   plant steps/s).
3. With `--mjx`: the same single run on the MJX plant.
4. With `--cases DIR`: every case of `hexjax.simulate.CASE_TABLES` on the analytic plant
   (and, with `--mjx`, the MJX plant), `DIR/<plant>/report.md` the tables beside the thesis's.
"""

import argparse
import os
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from hexjax import closed_loop, mjx_plant, xla_cpu
from hexjax.config import load_config
from hexjax.jobs import convert
from hexjax.jobs import simulate as simulate_job
from hexjax.jobs.simulate_report import summarize

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "thesis.yaml"


def timed(fn, *args, repeats: int) -> tuple[float, float, object]:
    """(compile s, best run s, result) of jitted `fn` on `args`."""
    start = time.perf_counter()
    compiled = jax.jit(fn).lower(*args).compile()
    compile_s = time.perf_counter() - start
    best, out = np.inf, None
    for _ in range(repeats):
        start = time.perf_counter()
        out = jax.block_until_ready(compiled(*args))
        best = min(best, time.perf_counter() - start)
    return compile_s, best, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=8, help="rollouts in the vmapped batch")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs after compile")
    parser.add_argument("--mjx", action="store_true", help="also on the MJX plant")
    parser.add_argument("--cases", default=None, metavar="DIR", help="run the case tables")
    parser.add_argument(
        "--concurrent-kernels",
        action="store_true",
        help="keep XLA:CPU's concurrent kernel scheduling (hexjax simulate turns it off)",
    )
    args = parser.parse_args()
    if not args.concurrent_kernels:
        xla_cpu.prefer_sequential_kernels()
    jax.config.update("jax_enable_x64", True)

    flags = os.environ.get("XLA_FLAGS", "")
    config = load_config(CONFIG)
    spec, dt = config.control, config.simulation.time_step
    desired = simulate_job.build_reference(config)
    steps = desired.t.shape[0]
    nominal, controller = convert.model(config), convert.controller(config)
    params = convert.controller_params(spec)
    scenario, key = convert.scenario(config), jax.random.key(0)

    def run(plant, params, desired):
        return closed_loop.closed_loop(plant, controller, params, desired, scenario, key, dt)

    analytic = closed_loop.analytic_plant(nominal)
    compile_s, run_s, out = timed(
        lambda p, d: run(analytic, p, d), params, desired, repeats=args.repeats
    )
    summary = summarize(*jax.tree.map(np.asarray, (desired, out)), dt)
    print(f"device: {jax.devices()[0]}; {steps} steps of {dt * 1e3:g} ms; XLA_FLAGS={flags!r}")
    print(
        f"analytic, one run: compile {compile_s:.1f} s, run {run_s:.3f} s "
        f"({run_s / steps * 1e6:.0f} µs/step); worst RMSE "
        f"{max(summary['rmse'].values()):.4f}, diverged {summary['diverged']}"
    )

    gains = jnp.geomspace(0.03, 3.0, args.batch)
    batch = jax.tree.map(lambda x: jnp.broadcast_to(x, (args.batch, *x.shape)), params)
    batch = batch._replace(
        sliding=batch.sliding._replace(
            switching_gain=jnp.broadcast_to(gains[:, None], (args.batch, 6))
        )
    )
    compile_s, run_s, _ = timed(
        jax.vmap(lambda p, d: run(analytic, p, d), (0, None)), batch, desired, repeats=args.repeats
    )
    print(
        f"analytic, vmapped batch of {args.batch}: compile {compile_s:.1f} s, run "
        f"{run_s:.3f} s = {args.batch / run_s:.2f} runs/s, "
        f"{args.batch * steps / run_s:.3g} plant steps/s"
    )

    if args.mjx:
        hexapod = mjx_plant.make_hexapod(nominal, config.servo.torque_limit, timestep=dt)
        plant = mjx_plant.closed_loop_plant(hexapod)
        compile_s, run_s, out = timed(lambda p, d: run(plant, p, d), params, desired, repeats=1)
        summary = summarize(*jax.tree.map(np.asarray, (desired, out)), dt)
        print(
            f"MJX, one run: compile {compile_s:.1f} s, run {run_s:.2f} s "
            f"({run_s / steps * 1e6:.0f} µs/step); worst RMSE "
            f"{max(summary['rmse'].values()):.4f}, diverged {summary['diverged']}"
        )

    if args.cases is not None:
        for plant_kind in ["analytic"] + (["mjx"] if args.mjx else []):
            out_dir = Path(args.cases) / plant_kind
            out_dir.mkdir(parents=True, exist_ok=True)
            start = time.perf_counter()
            simulate_job.run_cases(
                CONFIG,
                out_dir,
                plant=plant_kind,
                progress=lambda name, kind=plant_kind: print(f"  {kind}: {name}", flush=True),
            )
            print(
                f"{plant_kind} cases: {time.perf_counter() - start:.0f} s; {out_dir / 'report.md'}"
            )
            print((out_dir / "report.md").read_text())


if __name__ == "__main__":
    main()
