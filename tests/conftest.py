"""Test-wide settings (array shapes checked, float64, rank promotion an error, two CPU
devices, XLA:CPU set to compile fast, the compilation cache) and shared fixtures."""

import os

import jax
import pytest
from jaxtyping import install_import_hook

# Array shapes checked at every call (beartype through jaxtyping's import hook, before any
# hexjax module is imported): a function of `SHAPE_CHECKED` given, or returning, an array of
# another shape or kind than its signature says fails the test that called it.
SHAPE_CHECKED = ("hexjax.mechanism", "hexjax.planning", "hexjax.control")
install_import_hook(SHAPE_CHECKED, "beartype.beartype")

from hexjax.runtime import xla_cpu  # noqa: E402
from hexjax.runtime.compilation_cache import cache_compilations  # noqa: E402
from hexjax.viz.render_mujoco import choose_gl_backend  # noqa: E402
from tests.subprocesses import DEFAULT_EMITTERS  # noqa: E402

# MuJoCo renders offscreen (EGL or OSMesa, where found): chosen before anything imports mujoco.
choose_gl_backend()

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_rank_promotion", "raise")
# Two CPU devices, as `hexjax plan` makes on a 2-core machine: sharded evaluation is tested.
jax.config.update("jax_num_cpu_devices", 2)
# XLA:CPU at -O0 and with its older fusion emitters, for this process and the commands it
# starts (before JAX's first computation): most of the suite's time is compiling. Measured on
# the 2-core machine from an empty cache: -O0 took a golden-run, closed-loop and MOPSO subset
# from 213 to 175 s; the whole suite then took 580 s at -O0 alone and 435 s with the older
# emitters too (with the other trims of 2026-12-17). Neither allows fast-math, and every comparison
# with an independent reference holds under them; the older emitters round one multiply-add
# of a vmapped program differently from the unbatched one, so the two bit-for-bit batch tests
# run at the defaults (`tests.subprocesses.on_default_emitters`).
# Users' programs compile at XLA's default level (`hexjax plan` and `sweep plan` with the older
# emitters too, `hexjax.runtime.xla_cpu`); the flags are part of the persistent cache's key, so the
# suite's programs and theirs never mix.
# On an XLA without the older emitters (jaxlib >= 0.11) the suite runs on the defaults.
os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} --xla_backend_optimization_level=0"
if not os.environ.get(DEFAULT_EMITTERS):
    xla_cpu.older_fusion_emitters()
# Compiled programs kept on disk, as the command line keeps them (most of the suite's time is
# XLA compiling): a second run of the suite on the same machine compiles little.
cache_compilations()


@pytest.fixture(scope="session")
def config():
    """The default config, `configs/thesis.yaml`."""
    from .helpers import default_config

    return default_config()


@pytest.fixture(scope="session")
def model(config):
    """The dynamic model of the default config."""
    from hexjax.config import convert

    return convert.model(config)
