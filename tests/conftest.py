"""Test-wide settings (float64, silent rank promotion made an error) and shared fixtures."""

import jax
import pytest

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_rank_promotion", "raise")


@pytest.fixture(scope="session")
def config():
    """The default config, `configs/thesis.yaml`."""
    from .helpers import default_config

    return default_config()


@pytest.fixture(scope="session")
def model(config):
    """The dynamic model of the default config."""
    from hexjax.dynamics import build_model

    return build_model(config)
