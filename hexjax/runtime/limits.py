"""Sizes checked before work: a count against its limit, an estimated memory against the
machine's, each refused with an `InputError` naming the size and how to split the work.

The limits themselves live with what they bound (a sweep's cells in `hexjax.jobs.sweep`, an
animation's frames in `hexjax.viz.animation`, a closed loop's steps and memory in
`hexjax.jobs.simulate`); this module holds the one way to check them.
"""

import os

from hexjax.errors import InputError

__all__ = ["MEMORY_SHARE", "check_count", "check_memory", "machine_memory"]

MEMORY_SHARE = 0.5  # of the machine's memory, the most one run's estimate may take


def check_count(count: int, limit: int, what: str, advice: str) -> None:
    """Refuse `count` (of `what`, e.g. "--param: cells") past `limit`.

    Raises:
      InputError: ``WHAT: COUNT, more than LIMIT; ADVICE``.
    """
    if count > limit:
        raise InputError(f"{what}: {count:,}, more than the {limit:,} allowed; {advice}")


def machine_memory() -> int | None:
    """This machine's physical memory, bytes; None where the system does not say."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, OSError, ValueError):
        return None


def check_memory(needed: float, what: str, advice: str) -> None:
    """Refuse a run whose estimated memory, `needed` bytes, passes `MEMORY_SHARE` of the
    machine's.

    Raises:
      InputError: ``WHAT: about N GB of memory, more than half of this machine's M GB; ADVICE``.
    """
    memory = machine_memory()
    if memory is not None and needed > MEMORY_SHARE * memory:
        raise InputError(
            f"{what}: about {_gigabytes(needed)} of memory, more than {MEMORY_SHARE:.0%} of this "
            f"machine's {_gigabytes(memory)}; {advice}"
        )


def _gigabytes(n: float) -> str:
    return f"{n / 1e9:,.3g} GB"
