"""Test-wide settings (float64, rank promotion an error, two CPU devices, LLVM's
optimisations off, the compilation cache) and shared fixtures."""

import os

import jax
import pytest

from hexjax.compilation_cache import cache_compilations
from hexjax.render_mujoco import choose_gl_backend

# MuJoCo renders offscreen (EGL or OSMesa, where found): chosen before anything imports mujoco.
choose_gl_backend()

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_rank_promotion", "raise")
# Two CPU devices, as `hexjax plan` makes on a 2-core machine: sharded evaluation is tested.
jax.config.update("jax_num_cpu_devices", 2)
# XLA:CPU's backend at -O0, for this process and the commands it starts (before JAX's first
# computation): most of the suite's time is compiling, and a golden-run, closed-loop and MOPSO
# subset took 175 s at -O0 against 213 s at the default, with no result changed (neither
# level allows fast-math). Users' programs compile at the default level; the flags are part
# of the persistent cache's key, so the two never mix.
os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} --xla_backend_optimization_level=0"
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
    from hexjax.jobs import convert

    return convert.model(config)
