"""The closed loops of `hexjax bench simulate` as one Pallas kernel against the lanes program:
compile and run seconds of each, in one process, and the largest difference of their RMSEs.

    PYTHONPATH=. python benchmarks/closed_loop_kernel.py [--batch 4096] [--duration 10]
        [--block 32]
"""

import argparse
import json
import time

import jax
import jax.numpy as jnp

jax.config.update("jax_enable_x64", True)

from hexjax.config import load_config, with_overlay  # noqa: E402
from hexjax.jobs import bench  # noqa: E402
from hexjax.runtime import lane_scan  # noqa: E402


def timed(fn, *args):
    """(compile s, [run s, run s], output) of ``jax.jit(fn)`` on ``args``."""
    start = time.perf_counter()
    compiled = jax.jit(fn).lower(*args).compile()
    compile_s = time.perf_counter() - start
    runs = []
    for _ in range(2):
        start = time.perf_counter()
        out = jax.block_until_ready(compiled(*args))
        runs.append(time.perf_counter() - start)
    return compile_s, runs, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/thesis.yaml")
    parser.add_argument("--batch", type=int, default=4096)
    parser.add_argument("--duration", type=float, default=10.0, help="s")
    parser.add_argument("--block", type=int, default=lane_scan.DEFAULT_BLOCK)
    args = parser.parse_args()
    config = with_overlay(load_config(args.config), {"simulation": {"duration_s": args.duration}})
    lane_scan.DEFAULT_BLOCK = args.block
    result = {"device": str(jax.devices()[0].device_kind), "batch": args.batch, "block": args.block}
    outs = {}
    for loop in ("kernel", "lanes"):
        fn, params, desired = bench._rollouts(config, args.batch, "analytic", loop)
        compile_s, runs, outs[loop] = timed(fn, params, desired)
        result[loop] = {"compile_s": compile_s, "run_s": runs}
        print(loop, result[loop], flush=True)
    rmse = {loop: out[0] for loop, out in outs.items()}
    result["rmse_max_relative_difference"] = float(
        jnp.max(jnp.abs(rmse["kernel"] - rmse["lanes"])) / jnp.max(jnp.abs(rmse["lanes"]))
    )
    print(json.dumps(result))


if __name__ == "__main__":
    main()
