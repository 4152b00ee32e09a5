"""JAX's persistent compilation cache for the command line: one directory per machine type.

A repeated or resumed job loads its compiled programs instead of compiling them again (a
thesis-size plan compiles for ~35 s on a 2-core CPU). XLA:CPU compiles for the CPU it runs
on, so a home directory shared by machines of different CPUs must never hand one machine the
other's programs: each machine type (CPU model and feature flags, architecture, jaxlib
version) has its own directory, ``$XDG_CACHE_HOME/hexjax/jax/<jax version>-<machine key>``
(``XDG_CACHE_HOME`` defaults to ``~/.cache``). A directory the user chose
(``JAX_COMPILATION_CACHE_DIR`` or the ``jax_compilation_cache_dir`` option) wins.

Every program is kept, not only those that took a second or more to compile (JAX's default
``jax_persistent_cache_min_compile_time_secs``): a warm thesis-size `hexjax plan` would
otherwise compile some 66 small programs again (~1 s on a 2-core CPU; its process wall,
median of six interleaved warm runs each, 19.2 s against 20.7 s). A threshold the user set
(``JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS``) wins.

Log noise. Each program loaded from the cache makes XLA:CPU log the warning "Assume version
compatibility. PjRt-IFRT does not track XLA executable versions." (jaxlib 0.9). Turning the
cache on therefore raises XLA's C++ log threshold from warnings to errors, unless the user set
``TF_CPP_MIN_LOG_LEVEL`` to another level than 1 (which ``import jax`` sets when it is unset).
It is absl's minimum log level, read at each message, so it takes effect even after jaxlib has
loaded (the environment variable does only before). Errors still print. One of them, "Loading
XLA:CPU AOT result. … Machine type used for XLA:CPU compilation doesn't match the machine type
for execution", no severity threshold can drop without the other errors: with a directory per
machine type it can no longer come from another CPU's programs, only from XLA's own false
alarm on some AVX-512 CPUs, which takes the tuning attributes ``+prefer-no-gather`` and
``+prefer-no-scatter`` for missing features (jax-ml/jax#38445, openxla/xla#44565).
"""

import hashlib
import os
import platform
from importlib import metadata
from pathlib import Path

import jax
from jaxlib import utils as jaxlib_utils

__all__ = ["cache_compilations", "cpu_description", "machine_key"]

# /proc/cpuinfo fields that fix the code XLA:CPU generates (x86: model, flags; Arm: the rest).
_CPU_FIELDS = ("model name", "flags", "Features", "CPU implementer", "CPU part")
_ABSL_ERROR = 2  # absl LogSeverity: 0 info, 1 warning, 2 error, 3 fatal
_MIN_COMPILE_TIME = "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"
_JAX_LOG_LEVEL = "1"  # the TF_CPP_MIN_LOG_LEVEL that `import jax` sets if the user set none


def cache_compilations() -> Path:
    """Turn JAX's persistent compilation cache on, in this machine type's directory.

    Leaves a directory and a compile-time threshold the user chose as they are, keeps every
    program otherwise, and quiets XLA's warnings (see the module).

    Returns:
      The cache directory.
    """
    if jax.config.jax_compilation_cache_dir is None:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
        directory = base / "hexjax" / "jax" / f"{jax.__version__}-{machine_key()}"
        jax.config.update("jax_compilation_cache_dir", str(directory))
    if _MIN_COMPILE_TIME not in os.environ:
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    if os.environ.get("TF_CPP_MIN_LOG_LEVEL", _JAX_LOG_LEVEL) == _JAX_LOG_LEVEL:
        jaxlib_utils.absl_set_min_log_level(_ABSL_ERROR)
    return Path(jax.config.jax_compilation_cache_dir)


def machine_key(cpu: str | None = None) -> str:
    """16 hex digits that tell machine types apart: CPU, architecture and jaxlib version.

    Args:
      cpu: the CPU description; this machine's (`cpu_description`) if None.
    """
    parts = [cpu if cpu is not None else cpu_description(), platform.machine()]
    parts.append(metadata.version("jaxlib"))
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:16]


def cpu_description(cpuinfo: str | Path = "/proc/cpuinfo") -> str:
    """The first processor's model and feature flags from `cpuinfo`; without the file (not
    Linux), `platform.processor()`."""
    try:
        lines = Path(cpuinfo).read_text(errors="replace").splitlines()
    except OSError:
        return platform.processor()
    fields: dict[str, str] = {}
    for line in lines:
        name, _, value = line.partition(":")
        if name.strip() in _CPU_FIELDS:
            fields.setdefault(name.strip(), value.strip())
    return "\n".join(f"{name}: {value}" for name, value in sorted(fields.items()))
