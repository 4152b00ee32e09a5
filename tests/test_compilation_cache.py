"""The compilation cache: one directory per machine type, the user's own wins, and a warm start
prints none of XLA's cache warnings."""

import os
import re
import subprocess
import sys

import jax
import pytest

from hexjax.runtime import compilation_cache
from hexjax.runtime.compilation_cache import cache_compilations, cpu_description, machine_key


@pytest.fixture
def cache_dir_option():
    saved = (
        jax.config.jax_compilation_cache_dir,
        jax.config.jax_persistent_cache_min_compile_time_secs,
    )
    yield
    jax.config.update("jax_compilation_cache_dir", saved[0])
    jax.config.update("jax_persistent_cache_min_compile_time_secs", saved[1])


def test_the_cache_is_per_machine_type_unless_the_user_chose(
    tmp_path, monkeypatch, cache_dir_option
):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    jax.config.update("jax_compilation_cache_dir", None)
    expected = tmp_path / "hexjax" / "jax" / f"{jax.__version__}-{machine_key()}"
    assert cache_compilations() == expected
    jax.config.update("jax_compilation_cache_dir", str(tmp_path / "mine"))
    assert cache_compilations() == tmp_path / "mine", "the user's directory wins"


def test_every_program_is_kept_unless_the_user_set_a_threshold(monkeypatch, cache_dir_option):
    monkeypatch.delenv("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", raising=False)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)
    cache_compilations()
    assert jax.config.jax_persistent_cache_min_compile_time_secs == 0.0
    monkeypatch.setenv("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "2.5")
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 2.5)
    cache_compilations()
    assert jax.config.jax_persistent_cache_min_compile_time_secs == 2.5, "the user's wins"


def test_machines_of_other_cpus_get_other_keys(tmp_path, monkeypatch):
    info = tmp_path / "cpuinfo"
    info.write_text(
        "processor\t: 0\nmodel name\t: CPU A\nflags\t\t: fpu sse2 avx2\n\n"
        "processor\t: 1\nmodel name\t: CPU A\nflags\t\t: fpu sse2 avx2\n"
    )
    assert cpu_description(info) == "flags: fpu sse2 avx2\nmodel name: CPU A", "first processor"
    assert cpu_description(tmp_path / "absent") == compilation_cache.platform.processor()
    key = machine_key(cpu_description(info))
    assert len(key) == 16 and key == machine_key(cpu_description(info)), "stable"
    info.write_text("model name\t: CPU A\nflags\t\t: fpu sse2 avx2 avx512f\n")
    assert machine_key(cpu_description(info)) != key, "other flags, other directory"
    assert machine_key() == machine_key(cpu_description()), "this machine's by default"


_JIT = """
from hexjax.runtime.compilation_cache import cache_compilations
import jax, jax.numpy as jnp
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0)
jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
cache_compilations()
print(jax.jit(lambda x: jnp.sin(x) @ x.T)(jnp.ones((8, 8))).sum())
"""


def _run_twice(tmp_path, **env) -> str:
    """stderr of the warm (second) run of a small jitted program with the cache on."""
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path), **env}
    env.pop("JAX_COMPILATION_CACHE_DIR", None)
    runs = [
        subprocess.run([sys.executable, "-c", _JIT], env=env, capture_output=True, text=True)
        for _ in range(2)
    ]
    assert all(r.returncode == 0 for r in runs), runs[-1].stderr
    assert list((tmp_path / "hexjax" / "jax").iterdir()), "the cache was written"
    return runs[-1].stderr


def test_a_warm_start_prints_no_cache_warnings_unless_the_user_asks(tmp_path):
    assert "Assume version compatibility" not in _run_twice(tmp_path / "quiet")
    loud = _run_twice(tmp_path / "loud", TF_CPP_MIN_LOG_LEVEL="0")
    # XLA's info and warning lines (`I1222 03:06:17.312403 …`) print at the user's level; the
    # cache warning itself is jaxlib 0.9's (0.12 logs none).
    assert re.search(r"^[IW]\d{4} ", loud, re.MULTILINE), f"the user's log level wins:\n{loud}"
