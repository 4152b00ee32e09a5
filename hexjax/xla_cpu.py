"""One process-wide setting of XLA's CPU runtime, for the workloads that gain from it.

XLA:CPU runs independent kernels of a program concurrently on its thread pool. For a long
sequential loop of small kernels — the closed-loop `lax.scan` of `hexjax.simulate`, ~200
kernels of 6×6 work a step — the hand-offs cost more than the overlap gains; for wide batched
work — the planner's whole-swarm evaluation — the overlap pays. Measured on a 2-core CPU
(`benchmarks/bench_simulate.py`, `benchmarks/bench_plan.py`): one 10 s closed-loop run 0.51 s
→ 0.35 s sequential; ten planner iterations 25.8 s → 33.7 s. So `hexjax simulate` and the
simulation benchmark switch to sequential kernels, `hexjax plan` does not.
"""

import os

__all__ = ["SEQUENTIAL_FLAG", "prefer_sequential_kernels"]

SEQUENTIAL_FLAG = "--xla_cpu_enable_concurrency_optimized_scheduler=false"
_FLAG_NAME = SEQUENTIAL_FLAG.split("=")[0]


def prefer_sequential_kernels() -> bool:
    """Ask XLA:CPU to run a program's kernels one after another, for this process.

    Appends `SEQUENTIAL_FLAG` to `XLA_FLAGS` unless the user's `XLA_FLAGS` already sets that
    option (theirs wins). It takes effect only if called before JAX's first computation,
    which creates the CPU backend; later it changes nothing. Other backends ignore it.

    Returns:
      True if the flag was added.
    """
    flags = os.environ.get("XLA_FLAGS", "")
    if _FLAG_NAME in flags:
        return False
    os.environ["XLA_FLAGS"] = f"{flags} {SEQUENTIAL_FLAG}".strip()
    return True
