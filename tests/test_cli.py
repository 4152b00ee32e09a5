"""Process-wide settings the command line makes before a job."""

import os
from types import SimpleNamespace

import jax

from hexjax import xla_cpu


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


def test_older_emitters_are_asked_for_once_and_a_users_choice_wins(monkeypatch):
    monkeypatch.setenv("XLA_FLAGS", "--xla_cpu_use_fusion_emitters=true --other")
    assert not xla_cpu.older_fusion_emitters(), "the user's setting wins"
    assert os.environ["XLA_FLAGS"] == "--xla_cpu_use_fusion_emitters=true --other"
    monkeypatch.setenv("XLA_FLAGS", "--other")
    assert xla_cpu.older_fusion_emitters()
    assert os.environ["XLA_FLAGS"] == f"--other {xla_cpu.OLDER_EMITTERS_FLAG}"
    assert not xla_cpu.older_fusion_emitters(), "added once"
    assert os.environ["XLA_FLAGS"].count(xla_cpu.OLDER_EMITTERS_FLAG) == 1
