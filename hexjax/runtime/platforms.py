"""The JAX platform a process asked for (``JAX_PLATFORMS``), started or refused by name.

JAX starts its backends at its first computation; a ``JAX_PLATFORMS`` naming one that this
machine lacks (``gpu`` or ``cuda`` on a CPU-only one) fails there with a `RuntimeError` or a
bare `AssertionError` from deep inside. `start` starts them first, so that the command line
can refuse such a request with one message before any work, and before any run folder.
"""

import jax

from hexjax.errors import InputError

__all__ = ["start"]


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
