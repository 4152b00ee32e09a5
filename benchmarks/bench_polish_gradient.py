"""One gradient of the polish (`hexjax.moo.polish`): XLA's cost analysis and its run time.

    python benchmarks/bench_polish_gradient.py [--config configs/thesis.yaml] [--rows 8]

The polish's step is the gradient of a member's Chebyshev scalarisation plus the penalised
violation at low fidelity (`hexjax.planning.front_polish`), vmapped over ``--rows`` members
(`planner.polish_batch`'s default on a CPU: 8). This compiles that one gradient, prints its
FLOPs and bytes a row by XLA's cost analysis, then times it: the least and the median wall and
process-CPU microseconds a row over ``--rounds`` rounds of ``--calls`` calls, beside one
evaluation of the same rows. The CPU is shared: run it pinned to one core (``taskset -c 1``)
and compare CPU times of runs in one window. XLA's older fusion emitters are asked for, as
`hexjax plan` does (`hexjax.runtime.xla_cpu`); one CPU device.
"""

import argparse
import time

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from hexjax.config import load_config  # noqa: E402
from hexjax.jobs import plan_problem  # noqa: E402
from hexjax.moo import polish  # noqa: E402
from hexjax.planning import front_polish, stack  # noqa: E402
from hexjax.runtime import xla_cpu  # noqa: E402


def gradient_and_evaluation(config, rows: int):
    """``(gradient, evaluation, (x, weights))``: the polish's vmapped value and gradient
    ``(x (rows, d), weights (rows, m)) -> ((loss, (g, cv)), ∇)`` and its evaluation ``x ->
    (f, cv)``, jitted, and random members in the decision box with their own weights."""
    planning = plan_problem.planning_problem(config)
    spec = config.planner
    descent = jax.tree.map(lambda a: jnp.asarray(a)[0], front_polish._descent(stack([planning])))
    evaluate = descent.evaluation(spec.quadrature_nodes)
    lower, upper = planning.problem.lower, planning.problem.upper
    x = jax.random.uniform(jax.random.key(1), (rows, lower.size), minval=lower, maxval=upper)
    f, _ = jax.vmap(evaluate)(x)
    lowest, spread = f.min(axis=0), f.max(axis=0) - f.min(axis=0)
    weights = polish.chebyshev_weights(f, lowest, spread)
    settings = polish.Settings(spec.polish_learning_rate, **front_polish.POLISH_SETTINGS)

    def loss(y, weights):  # as `polish.polish` descends
        f_y, cv = evaluate(y)
        g = polish.scalarisation(f_y, weights, lowest, spread, settings.temperature)
        return g + settings.penalty * cv, (g, cv)

    gradient = jax.jit(jax.vmap(jax.value_and_grad(loss, has_aux=True)))
    return gradient, jax.jit(jax.vmap(evaluate)), (x, weights)


def measure(name: str, function, args, rows: int, rounds: int, calls: int) -> None:
    """Print ``function``'s FLOPs and bytes a row and its least and median µs a row."""
    compiled = function.lower(*args).compile()
    cost = compiled.cost_analysis()
    cost = cost[0] if isinstance(cost, list) else cost
    jax.block_until_ready(compiled(*args))
    wall, cpu = [], []
    for _ in range(rounds):
        started, cpu_started = time.perf_counter(), time.process_time()
        for _ in range(calls):
            out = compiled(*args)
        jax.block_until_ready(out)
        wall.append((time.perf_counter() - started) / calls / rows * 1e6)
        cpu.append((time.process_time() - cpu_started) / calls / rows * 1e6)
    flops, bytes_accessed = (cost[key] / rows for key in ("flops", "bytes accessed"))
    print(
        f"{name}: {flops / 1e6:.3f} MFLOP and {bytes_accessed / 1e6:.2f} MB a row; µs a row: "
        f"wall {min(wall):.0f} (median {np.median(wall):.0f}), CPU "
        f"{min(cpu):.0f} (median {np.median(cpu):.0f})"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/thesis.yaml")
    parser.add_argument("--rows", type=int, default=8)
    parser.add_argument("--rounds", type=int, default=10)
    parser.add_argument("--calls", type=int, default=200)
    args = parser.parse_args()
    xla_cpu.older_fusion_emitters()  # before the first computation, as `hexjax plan`
    gradient, evaluation, (x, weights) = gradient_and_evaluation(
        load_config(args.config), args.rows
    )
    timing = (args.rows, args.rounds, args.calls)
    measure(f"polish gradient, {args.rows} rows", gradient, (x, weights), *timing)
    measure(f"evaluation, {args.rows} rows", evaluation, (x,), *timing)


if __name__ == "__main__":
    main()
