"""The cost of the tuning gradient against its forward rollout, and its memory.

    python benchmarks/bench_tune.py [--duration 10] [--case tune/multisine-heavy]
        [--modes forward reverse] [--chunk 100] [--repeats 3]

One training scenario (a case on the default config) over ``--duration`` seconds at the
config's 1 kHz: the tuning loss forward, its gradient in every tuned parameter by forward mode
(`jax.jacfwd`) and by reverse mode through the scan in `jax.checkpoint`ed chunks of
``--chunk`` steps (add ``plain`` to ``--modes`` for reverse mode without checkpoints). Prints
compile seconds, the best of ``--repeats`` runs, the ratio to the forward run, and XLA's
memory analysis of each compiled program (arguments, outputs and temporaries: its peak
working set on the host).
"""

import argparse
import time

import jax

jax.config.update("jax_enable_x64", True)

from hexjax import xla_cpu  # noqa: E402
from hexjax.config import load_config, with_overlay  # noqa: E402
from hexjax.jobs import tune as job  # noqa: E402


def measure(fn, arg, repeats: int):
    """(compile s, best run s, bytes of the compiled program's working set)."""
    start = time.perf_counter()
    compiled = jax.jit(fn).lower(arg).compile()
    compile_s = time.perf_counter() - start
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        jax.block_until_ready(compiled(arg))
        best = min(best, time.perf_counter() - start)
    memory = compiled.memory_analysis()
    peak = None
    if memory is not None:
        peak = sum(
            getattr(memory, f"{kind}_size_in_bytes", 0) for kind in ("argument", "output", "temp")
        )
    return compile_s, best, peak


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/thesis.yaml")
    parser.add_argument("--case", default="tune/multisine-heavy")
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--modes", nargs="+", default=["forward", "reverse"])
    parser.add_argument("--chunk", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    xla_cpu.prefer_sequential_kernels()

    config = load_config(args.config)
    section = {"duration_s": args.duration, "training": [args.case], "checkpoint_chunk": args.chunk}
    problems = {
        "forward": with_overlay(config, {"tune": section | {"gradient": "forward"}}),
        "reverse": with_overlay(config, {"tune": section | {"gradient": "reverse"}}),
    }
    plain = job.problem(problems["forward"])
    theta = plain.theta
    rows = [("loss, forward", *measure(lambda th: plain.loss_of(th)[0], theta, args.repeats))]
    if "forward" in args.modes:
        grad = jax.jacfwd(lambda th: plain.loss_of(th)[0])
        rows.append(("gradient, forward mode", *measure(grad, theta, args.repeats)))
    if "reverse" in args.modes:
        chunked = job.problem(problems["reverse"])
        grad = jax.grad(lambda th: chunked.loss_of(th)[0])
        rows.append((f"gradient, reverse, chunks of {args.chunk}", *measure(grad, theta, 1)))
    if "plain" in args.modes:
        grad = jax.grad(lambda th: plain.loss_of(th)[0])
        rows.append(("gradient, reverse, no checkpoints", *measure(grad, theta, 1)))
    steps = round(args.duration / config.simulation.time_step)
    print(f"device {jax.devices()[0]}; {args.case}, {steps} steps; {theta.size} parameters")
    forward_s = rows[0][2]
    for name, compile_s, run_s, peak in rows:
        memory = f"{peak / 2**20:.1f} MiB" if peak is not None else "n/a"
        print(
            f"{name:38s} compile {compile_s:6.1f} s  run {run_s:7.3f} s  "
            f"({run_s / forward_s:4.1f}x forward)  working set {memory}"
        )


if __name__ == "__main__":
    main()
