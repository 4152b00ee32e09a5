"""Process-wide settings the command line makes before a job."""

import os
from types import SimpleNamespace

import jax

from hexjax import cli, xla_cpu


def test_compilation_cache_goes_to_the_xdg_cache_unless_the_user_chose(tmp_path, monkeypatch):
    saved = jax.config.jax_compilation_cache_dir
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    try:
        jax.config.update("jax_compilation_cache_dir", None)
        assert cli.cache_compilations() == tmp_path / "hexjax" / "jax"
        jax.config.update("jax_compilation_cache_dir", str(tmp_path / "mine"))
        assert cli.cache_compilations() == tmp_path / "mine", "the user's directory wins"
    finally:
        jax.config.update("jax_compilation_cache_dir", saved)


def test_device_split_leaves_a_chosen_count(monkeypatch):
    """conftest chose two CPU devices, which stay; left unset, the count becomes the cores."""
    assert not xla_cpu.one_device_per_core(), "a chosen count wins"
    assert jax.config.jax_num_cpu_devices == 2
    updates = []
    unset = SimpleNamespace(jax_num_cpu_devices=-1, update=lambda *a: updates.append(a))
    monkeypatch.setattr(xla_cpu, "jax", SimpleNamespace(config=unset))
    monkeypatch.delenv("XLA_FLAGS", raising=False)
    assert xla_cpu.one_device_per_core()
    assert updates == [("jax_num_cpu_devices", len(os.sched_getaffinity(0)))]
