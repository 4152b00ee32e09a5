"""The JAX platform a process asked for (``JAX_PLATFORMS``), started or refused by name, and
its device memory taken as programs need it.

JAX starts its backends at its first computation; a ``JAX_PLATFORMS`` naming one that this
machine lacks (``gpu`` or ``cuda`` on a CPU-only one) fails there with a `RuntimeError` or a
bare `AssertionError` from deep inside. `start` starts them first, so that the command line
can refuse such a request with one message before any work, and before any run folder.

On a GPU, JAX's allocator takes 75 % of the card's memory at the first transfer: 0.76–0.83 s
of a process on an H100 (0.003 s taking it on demand), a tenth of a warm `hexjax plan`.
`memory_on_demand` has the allocator grow as the programs need it instead, unless the user
chose (``XLA_PYTHON_CLIENT_PREALLOCATE`` set).
"""

import os

import jax

from hexjax.errors import InputError

__all__ = ["memory_on_demand", "start"]


def memory_on_demand() -> None:
    """Device memory allocated as the programs need it, not 75 % of it at the start, unless
    ``XLA_PYTHON_CLIENT_PREALLOCATE`` says otherwise. Call it before JAX's first transfer."""
    os.environ.setdefault("XLA_PYTHON_CLIENT_PREALLOCATE", "false")


def start() -> list[jax.Device]:
    """Start JAX's backends (once: later calls cost nothing) and return its devices.

    Make it after the settings that must precede JAX's first computation
    (`hexjax.runtime.xla_cpu`, `hexjax.runtime.sharding.join`).

    Raises:
      InputError: a backend that ``JAX_PLATFORMS`` asks for cannot start here; the message
        names it and the platforms that do start.
    """
    try:
        return jax.devices()
    except (RuntimeError, AssertionError) as err:  # what a missing platform raises varies
        asked = jax.config.jax_platforms
        reason = str(err).split("\n")[0][:200] or type(err).__name__
    jax.config.update("jax_platforms", "")  # every platform that starts: to name them
    try:
        here = ", ".join(sorted({device.platform for device in jax.devices()}))
    except (RuntimeError, AssertionError):
        here = "none"
    raise InputError(
        f"JAX_PLATFORMS={asked}: that platform cannot start on this machine ({reason}); "
        f"the platforms here: {here}. Unset JAX_PLATFORMS, or set it to one of them"
    )
