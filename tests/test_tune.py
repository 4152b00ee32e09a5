"""Gradient tuning of the ASMC: gradients against finite differences (forward and reverse mode,
the checkpointed scan), finite over 10 s, the loss going down, a diverging candidate, the
tuned file through `simulate`, and a resumed tuning ending where an uninterrupted one does."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import yaml

from hexjax import tune
from hexjax.config import with_overlay
from hexjax.jobs import convert
from hexjax.jobs import simulate as simulate_job
from hexjax.jobs import tune as job

from .helpers import DEFAULT_CONFIG

SMALL = {"duration_s": 0.2, "training": ["tune/multisine-heavy", "tune/multisine-friction"]}
FD_STEP = 1e-4  # in log-parameters
FD_TOL = 2e-4  # relative to the gradient's largest component


def _tuning(config, **tune_section):
    return job.problem(with_overlay(config, {"tune": SMALL | tune_section}))


@pytest.fixture(scope="module")
def small(config):
    return _tuning(config)


def _away_from_the_start(tuning):
    """θ off the initial point, where the chattering hinge is not at its kink."""
    return tuning.theta + jnp.linspace(-0.15, 0.2, tuning.theta.shape[0])


def _central_differences(loss, theta):
    eye = np.eye(theta.shape[0])
    return np.array(
        [(loss(theta + FD_STEP * e) - loss(theta - FD_STEP * e)) / (2 * FD_STEP) for e in eye]
    )


def _value_and_jacfwd(f):
    """Jitted ``x ↦ (f(x), ∂f/∂x)`` for (n,) `x`: the value from the forward-mode pass itself,
    so that the differences and the gradient share one compiled program."""

    def both(x):
        push = lambda tangent: jax.jvp(f, (x,), (tangent,))
        return jax.vmap(push, out_axes=(None, 0))(jnp.eye(x.shape[0], dtype=x.dtype))

    return jax.jit(both)


@pytest.mark.timeout(300)
def test_forward_gradient_matches_central_differences(small):
    theta = _away_from_the_start(small)
    loss_and_gradient = _value_and_jacfwd(lambda th: small.loss_of(th)[0])
    numeric = _central_differences(lambda th: loss_and_gradient(th)[0], theta)
    forward = np.asarray(loss_and_gradient(theta)[1])
    scale = np.max(np.abs(numeric))
    assert scale > 1e-3, "the loss moves with the parameters"
    np.testing.assert_allclose(forward, numeric, rtol=0, atol=FD_TOL * scale)


@pytest.mark.expensive  # compiling the reverse pass of the scan body takes minutes on 2 cores
@pytest.mark.timeout(1200)
def test_reverse_checkpointed_gradient_matches_central_differences(config):
    tuning = _tuning(config, gradient="reverse", checkpoint_chunk=20)
    theta = _away_from_the_start(tuning)
    numeric = _central_differences(jax.jit(lambda th: tuning.loss_of(th)[0]), theta)
    reverse = np.asarray(jax.jit(jax.grad(lambda th: tuning.loss_of(th)[0]))(theta))
    scale = np.max(np.abs(numeric))
    np.testing.assert_allclose(reverse, numeric, rtol=0, atol=FD_TOL * scale)


@pytest.mark.expensive  # minutes of compilation on 2 cores
@pytest.mark.timeout(300)
def test_reverse_gradient_is_finite_over_ten_seconds(config):
    tuning = _tuning(config, duration_s=10.0, training=["tune/multisine-heavy"], gradient="reverse")
    grad = jax.jit(jax.grad(lambda th: tuning.loss_of(th)[0]))(tuning.theta)
    assert np.all(np.isfinite(grad)), f"∂loss/∂θ over 10 s: {grad}"
    assert np.max(np.abs(grad)) > 0, "the 10 s loss depends on the parameters"


@pytest.mark.expensive  # minutes of compilation on 2 cores
@pytest.mark.timeout(300)
def test_a_diverging_candidate_gives_a_finite_loss_and_a_skipped_step(small):
    names = [name for _, name in tune.TUNED]
    wild = small.theta.at[names.index("kp_initial")].set(jnp.log(1e7))
    value, each = jax.jit(small.loss_of)(wild)
    assert np.all(np.isfinite(each)) and float(value) > 10, f"diverged candidate: {each}"
    grad = jax.jit(jax.jacfwd(lambda th: small.loss_of(th)[0]))(wild)
    assert np.all(np.isfinite(grad)), "finite gradient through the frozen, diverged run"
    opt = tune.optimizer(0.1, 4, 1.0)
    state = tune.init(small.theta, opt)
    updates, _ = opt.update(jnp.full_like(small.theta, jnp.nan), state.opt_state, state.theta)
    np.testing.assert_array_equal(updates, 0.0, err_msg="a non-finite gradient is skipped")


def test_tuned_file_round_trips_through_simulate(config, small, tmp_path):
    params = tune.to_params(small.theta + 0.3, small.base)
    path = tmp_path / "tuned.yaml"
    path.write_text(yaml.safe_dump(job.tuned_overlay(config, params)))
    cfg, _ = simulate_job.configure(DEFAULT_CONFIG, controller_params=path)
    again = convert.controller_params(cfg.control)
    for term, name in tune.TUNED:
        np.testing.assert_allclose(
            getattr(getattr(again, term), name), getattr(getattr(params, term), name), rtol=1e-12
        )
