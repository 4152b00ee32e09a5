"""Process-wide settings the command line makes before a job."""

import logging
import os
import subprocess
import sys
from types import SimpleNamespace

import jax
import jaxlib.version

from hexjax.runtime import xla_cpu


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
    monkeypatch.setattr(xla_cpu, "jaxlib_version", lambda: (0, 10, 2))
    monkeypatch.setenv("XLA_FLAGS", "--xla_cpu_use_fusion_emitters=true --other")
    assert not xla_cpu.older_fusion_emitters(), "the user's setting wins"
    assert os.environ["XLA_FLAGS"] == "--xla_cpu_use_fusion_emitters=true --other"
    monkeypatch.setenv("XLA_FLAGS", "--other")
    assert xla_cpu.older_fusion_emitters()
    assert os.environ["XLA_FLAGS"] == f"--other {xla_cpu.OLDER_EMITTERS.setting}"
    assert not xla_cpu.older_fusion_emitters(), "added once"
    assert os.environ["XLA_FLAGS"].count(xla_cpu.OLDER_EMITTERS.setting) == 1


def test_a_flag_this_xla_does_not_know_is_never_passed(monkeypatch, caplog):
    """jaxlib 0.11 and later abort the process on the older emitters' flag."""
    monkeypatch.setattr(xla_cpu, "jaxlib_version", lambda: (0, 11, 2))
    monkeypatch.setenv("XLA_FLAGS", "--other")
    with caplog.at_level(logging.DEBUG, logger=xla_cpu.__name__):
        assert not xla_cpu.older_fusion_emitters()
    assert os.environ["XLA_FLAGS"] == "--other"
    assert "--xla_cpu_use_fusion_emitters skipped: jaxlib (0, 11, 2)" in caplog.text
    assert xla_cpu.prefer_sequential_kernels(), "a flag every release knows is still passed"


def test_flag_releases():
    flag = xla_cpu.XlaFlag("--xla_x=1", removed_in=(0, 11))
    assert flag.name == "--xla_x"
    assert flag.known_to((0, 10, 2)) and flag.known_to((0, 9))
    assert not flag.known_to((0, 11)) and not flag.known_to((0, 12, 1))
    assert xla_cpu.XlaFlag("--xla_y=1").known_to((9, 0))
    assert xla_cpu.jaxlib_version() == tuple(int(p) for p in jaxlib.version.__version__.split("."))


def test_every_flag_hexjax_adds_is_known_to_this_xla():
    """A process with every flag the command line may add starts its CPU backend (an unknown
    flag aborts it: exit -6)."""
    script = (
        "from hexjax.runtime import xla_cpu\n"
        "xla_cpu.prefer_sequential_kernels(); xla_cpu.older_fusion_emitters()\n"
        "import jax; print(jax.devices('cpu'))\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    result = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, f"the CPU backend did not start:\n{result.stderr[-2000:]}"
