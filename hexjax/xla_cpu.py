"""Process-wide settings of XLA's CPU runtime, for the workloads that gain from them.

All take effect only if made before JAX's first computation, which creates the CPU backend;
later they change nothing. Other backends ignore them.

- Sequential kernels. XLA:CPU runs independent kernels of a program concurrently on its
  thread pool. For a long sequential loop of small kernels — the closed-loop `lax.scan` of
  `hexjax.simulate`, ~200 kernels of 6×6 work a step — the hand-offs cost more than the
  overlap gains: one 10 s closed-loop run 0.51 s → 0.35 s sequential on a 2-core CPU
  (`hexjax bench simulate`). `hexjax simulate` switches to them.
- One device per core. One candidate's trajectory evaluation is a chain of small kernels
  that keeps about one core busy; split into one CPU device per core, the planner deals its
  candidates out over the devices (`hexjax.mopso.Problem.n_devices`): a swarm's evaluation
  7.4 → 3.3 ms a candidate on 2 cores (`benchmarks/bench_plan.py`). `hexjax plan` does so.
- Older fusion emitters. XLA:CPU's default (MLIR) fusion emitters compile the planner's
  programs more slowly than the older ones and run them no faster: a cold thesis-size
  `hexjax plan` 154 → 120 s on a 2-core CPU (its polish program compiles in 33 s instead of
  53 s), warm 30.3 → 30.2 s, the same pick to 1e-15. `hexjax plan` and `hexjax sweep plan`
  use them.
"""

import os

import jax

__all__ = [
    "OLDER_EMITTERS_FLAG",
    "SEQUENTIAL_FLAG",
    "older_fusion_emitters",
    "one_device_per_core",
    "prefer_sequential_kernels",
    "usable_cores",
]

SEQUENTIAL_FLAG = "--xla_cpu_enable_concurrency_optimized_scheduler=false"
OLDER_EMITTERS_FLAG = "--xla_cpu_use_fusion_emitters=false"
_DEVICE_COUNT_FLAG = "--xla_force_host_platform_device_count"


def prefer_sequential_kernels() -> bool:
    """Ask XLA:CPU to run a program's kernels one after another, for this process.

    Appends `SEQUENTIAL_FLAG` to `XLA_FLAGS` unless the user's `XLA_FLAGS` already sets that
    option (theirs wins).

    Returns:
      True if the flag was added.
    """
    return _add_flag(SEQUENTIAL_FLAG)


def older_fusion_emitters() -> bool:
    """Ask XLA:CPU for its older fusion emitters, for this process.

    Appends `OLDER_EMITTERS_FLAG` to `XLA_FLAGS` unless the user's `XLA_FLAGS` already sets
    that option (theirs wins).

    Returns:
      True if the flag was added.
    """
    return _add_flag(OLDER_EMITTERS_FLAG)


def _add_flag(flag: str) -> bool:
    flags = os.environ.get("XLA_FLAGS", "")
    if flag.split("=")[0] in flags:
        return False
    os.environ["XLA_FLAGS"] = f"{flags} {flag}".strip()
    return True


def one_device_per_core() -> bool:
    """Split the CPU into one JAX device per core this process may use, for this process.

    Sets ``jax_num_cpu_devices`` unless the user chose a count (that option, or the device
    count flag in `XLA_FLAGS`; theirs wins).

    Returns:
      True if the count was set.
    """
    if jax.config.jax_num_cpu_devices != -1 or _DEVICE_COUNT_FLAG in os.environ.get(
        "XLA_FLAGS", ""
    ):
        return False
    jax.config.update("jax_num_cpu_devices", usable_cores())
    return True


def usable_cores() -> int:
    """Cores this process may run on (its affinity mask where the OS has one)."""
    if hasattr(os, "sched_getaffinity"):  # Linux
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1
