"""Process-wide settings of XLA's CPU runtime, for the workloads that gain from them.

All take effect only if made before JAX's first computation, which creates the CPU backend;
later they change nothing. Other backends ignore them.

- Sequential kernels. XLA:CPU runs independent kernels of a program concurrently on its
  thread pool. For a long sequential loop of small kernels — the closed-loop `lax.scan` of
  `hexjax simulate`, ~200 kernels of 6×6 work a step — the hand-offs cost more than the
  overlap gains: one 10 s closed-loop run 0.51 s → 0.35 s sequential on a 2-core CPU
  (`hexjax bench simulate`). `hexjax simulate` switches to them.
- One device per core. One candidate's trajectory evaluation is a chain of small kernels
  that keeps about one core busy; split into one CPU device per core, the planner deals its
  candidates out over the devices (`hexjax.moo.mopso.Problem.n_devices`): a swarm's evaluation
  7.4 → 3.3 ms a candidate on 2 cores (`benchmarks/bench_plan.py`). `hexjax plan` does so.
- Older fusion emitters. XLA:CPU's default (MLIR) fusion emitters compile the planner's
  programs more slowly than the older ones and run them no faster: a cold thesis-size
  `hexjax plan` 154 → 120 s on a 2-core CPU (its polish program compiles in 33 s instead of
  53 s), warm 30.3 → 30.2 s, the same pick to 1e-15. `hexjax plan` and `hexjax sweep plan`
  use them where XLA still has them (jaxlib < 0.11).

A flag is passed only to the XLA releases that know it (`XlaFlag.removed_in`): XLA aborts the
process on an unknown one.
"""

import logging
import os
from importlib import metadata
from typing import NamedTuple

import jax

__all__ = [
    "OLDER_EMITTERS",
    "SEQUENTIAL",
    "XlaFlag",
    "jaxlib_version",
    "older_fusion_emitters",
    "one_device_per_core",
    "prefer_sequential_kernels",
    "usable_cores",
]

_log = logging.getLogger(__name__)


class XlaFlag(NamedTuple):
    """One setting of `XLA_FLAGS`, with the XLA releases that know it.

    XLA aborts the process on a flag it does not know (``Unknown flag in XLA_FLAGS``), whatever
    the backend, so a flag is only ever passed to the releases that have it.
    """

    setting: str  # "--name=value"
    removed_in: tuple[int, ...] | None = None  # first jaxlib release without it; None: all have it

    @property
    def name(self) -> str:
        """The flag's name, ``--name``."""
        return self.setting.split("=")[0]

    def known_to(self, version: tuple[int, ...]) -> bool:
        """Whether the XLA of jaxlib `version` (e.g. ``(0, 11, 2)``) knows this flag."""
        return self.removed_in is None or version < self.removed_in


SEQUENTIAL = XlaFlag("--xla_cpu_enable_concurrency_optimized_scheduler=false")
# Measured unknown to jaxlib 0.11.2 and 0.12.1, known to 0.9.2 and 0.10.2.
OLDER_EMITTERS = XlaFlag("--xla_cpu_use_fusion_emitters=false", removed_in=(0, 11))
_DEVICE_COUNT_FLAG = "--xla_force_host_platform_device_count"


def jaxlib_version() -> tuple[int, ...]:
    """The installed jaxlib's release as integers, e.g. ``(0, 9, 2)`` (without importing it)."""
    release = metadata.version("jaxlib").split("+")[0]
    return tuple(int(part) for part in release.split(".") if part.isdigit())


def prefer_sequential_kernels() -> bool:
    """Ask XLA:CPU to run a program's kernels one after another, for this process.

    Appends `SEQUENTIAL` to `XLA_FLAGS` (see `add_flag`).

    Returns:
      True if the flag was added.
    """
    return add_flag(SEQUENTIAL)


def older_fusion_emitters() -> bool:
    """Ask XLA:CPU for its older fusion emitters, for this process.

    Appends `OLDER_EMITTERS` to `XLA_FLAGS` where this XLA still has them (see `add_flag`).

    Returns:
      True if the flag was added.
    """
    return add_flag(OLDER_EMITTERS)


def add_flag(flag: XlaFlag, version: tuple[int, ...] | None = None) -> bool:
    """Append `flag` to `XLA_FLAGS`, unless the user's `XLA_FLAGS` already sets that option
    (theirs wins) or the XLA of jaxlib `version` (the installed one if None) does not know it
    (skipped with a debug-level log line: XLA would abort the process).

    Returns:
      True if the flag was added.
    """
    version = jaxlib_version() if version is None else version
    if not flag.known_to(version):
        _log.debug("%s skipped: jaxlib %s does not know it", flag.name, version)
        return False
    flags = os.environ.get("XLA_FLAGS", "")
    if flag.name in flags:
        return False
    os.environ["XLA_FLAGS"] = f"{flags} {flag.setting}".strip()
    return True


def one_device_per_core() -> bool:
    """Split the CPU into one JAX device per core this process may use, for this process.

    Sets ``jax_num_cpu_devices`` unless the user chose a count (that option, or the device
    count flag in `XLA_FLAGS`; theirs wins) or this JAX lacks the option (skipped, with a
    debug-level log line).

    Returns:
      True if the count was set.
    """
    if not hasattr(jax.config, "jax_num_cpu_devices"):
        _log.debug("one device per core skipped: jax %s lacks jax_num_cpu_devices", jax.__version__)
        return False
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
