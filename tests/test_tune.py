"""Gradient tuning of the ASMC: gradients against finite differences (forward and reverse mode,
the checkpointed scan), finite over 10 s, the loss going down, a diverging candidate, the
tuned file through `simulate`, the chattering hinge, and a resumed tuning ending where an
uninterrupted one does."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import yaml

from hexjax import control, tune
from hexjax.config import with_overlay
from hexjax.jobs import convert
from hexjax.jobs import simulate as simulate_job
from hexjax.jobs import tune as job

from .helpers import DEFAULT_CONFIG

SMALL = {"duration_s": 0.1, "training": ["tune/multisine-heavy", "tune/multisine-friction"]}
FD_STEP = 1e-4  # in log-parameters
FD_TOL = 2e-4  # relative to the gradient's largest component


def _tuning(config, **tune_section):
    return job.problem(with_overlay(config, {"tune": SMALL | tune_section}))


@pytest.fixture(scope="module")
def small(config):
    return _tuning(config)


def _loss(tuning):
    """θ -> the tuning's loss, against the training scenarios' metrics at its start."""
    initial = tuning.evaluate(tuning.theta)
    return lambda theta: tuning.loss_of(theta, initial)[0]


def _away_from_the_start(tuning):
    """θ off the initial point, where the chattering hinge is not at its kink."""
    return tuning.theta + jnp.linspace(-0.15, 0.2, tuning.theta.shape[0])


def _central_differences(loss, theta):
    eye = np.eye(theta.shape[0])
    return np.array(
        [(loss(theta + FD_STEP * e) - loss(theta - FD_STEP * e)) / (2 * FD_STEP) for e in eye]
    )


def _value_and_jacfwd(tuning):
    """Jitted ``(θ, reference) ↦ (loss, ∂loss/∂θ, (per-scenario losses, metrics at θ))`` for
    (n,) θ: the value from the forward-mode pass itself, so that the reference, the
    differences and the gradient share one compiled program."""

    def both(theta, initial):
        loss = lambda th: tuning.loss_of(th, initial)
        push = lambda tangent: jax.jvp(loss, (theta,), (tangent,), has_aux=True)
        eye = jnp.eye(theta.shape[0], dtype=theta.dtype)
        return jax.vmap(push, out_axes=(None, 0, None))(eye)

    return jax.jit(both)


@pytest.mark.timeout(300)
def test_forward_gradient_matches_central_differences(small):
    loss_and_gradient = _value_and_jacfwd(small)
    unit = tune.unit_metrics(len(small.titles), small.theta.dtype)
    initial = loss_and_gradient(small.theta, unit)[2][1]  # the metrics at the start
    theta = _away_from_the_start(small)
    numeric = _central_differences(lambda th: loss_and_gradient(th, initial)[0], theta)
    forward = np.asarray(loss_and_gradient(theta, initial)[1])
    scale = np.max(np.abs(numeric))
    assert scale > 1e-3, "the loss moves with the parameters"
    np.testing.assert_allclose(forward, numeric, rtol=0, atol=FD_TOL * scale)


@pytest.mark.expensive  # compiling the reverse pass of the scan body takes minutes on 2 cores
@pytest.mark.timeout(1200)
def test_reverse_checkpointed_gradient_matches_central_differences(config):
    tuning = _tuning(config, gradient="reverse", checkpoint_chunk=20)
    theta, loss = _away_from_the_start(tuning), _loss(tuning)
    numeric = _central_differences(jax.jit(loss), theta)
    reverse = np.asarray(jax.jit(jax.grad(loss))(theta))
    scale = np.max(np.abs(numeric))
    np.testing.assert_allclose(reverse, numeric, rtol=0, atol=FD_TOL * scale)


@pytest.mark.expensive  # minutes of compilation on 2 cores
@pytest.mark.timeout(300)
def test_reverse_gradient_is_finite_over_ten_seconds(config):
    tuning = _tuning(config, duration_s=10.0, training=["tune/multisine-heavy"], gradient="reverse")
    grad = jax.jit(jax.grad(_loss(tuning)))(tuning.theta)
    assert np.all(np.isfinite(grad)), f"∂loss/∂θ over 10 s: {grad}"
    assert np.max(np.abs(grad)) > 0, "the 10 s loss depends on the parameters"


@pytest.mark.expensive  # minutes of compilation on 2 cores
@pytest.mark.timeout(300)
def test_a_diverging_candidate_gives_a_finite_loss_and_a_skipped_step(small):
    names = [name for _, name in tune.TUNED]
    wild = small.theta.at[names.index("kp_initial")].set(jnp.log(1e7))
    initial = small.evaluate(small.theta)
    value, (each, _) = jax.jit(small.loss_of)(wild, initial)
    assert np.all(np.isfinite(each)) and float(value) > 10, f"diverged candidate: {each}"
    grad = jax.jit(jax.jacfwd(_loss(small)))(wild)
    assert np.all(np.isfinite(grad)), "finite gradient through the frozen, diverged run"
    opt = tune.optimizer(0.1, 4, 1.0)
    state = tune.init(small.theta, opt, initial)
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


@pytest.fixture(scope="module")
def tiny_loss(config):
    """The small problem at 0.1 s with a free reference: `loss(θ, reference)` -> (S,) each
    scenario's loss and `evaluate(θ)` -> `tune.Metrics` from one compiled program; θ, the
    batch, the weights."""
    cfg = with_overlay(config, {"tune": SMALL})
    batch, _ = job.training_batch(cfg)
    base = convert.controller_params(cfg.control)
    controller = control.make_controller(convert.model(cfg), "asmc", "tanh")
    weights = tune.Weights(*map(jnp.asarray, (0.02, 30.0, 10.0, 0.95)))
    dt = cfg.simulation.time_step
    parts = jax.jit(
        lambda theta, initial: tune.loss(theta, base, batch, initial, controller, weights, dt)[1]
    )
    theta = tune.from_params(base, False)
    unit = tune.unit_metrics(batch.key.shape[0], theta.dtype)

    def loss(theta, initial):
        return parts(theta, initial)[0]

    def evaluate(theta):
        return parts(theta, unit)[1]

    return loss, evaluate, theta, batch, weights


def test_chattering_hinge_is_zero_below_the_margin_and_squared_above(tiny_loss):
    loss, evaluate, theta, batch, weights = tiny_loss
    now = evaluate(theta)
    torque = weights.torque * now.excess / batch.scenario.torque_limit**2
    for ratio in (0.5, 0.95, 1.0, 1.3):  # chattering / chattering₀, against the margin 0.95
        initial = now._replace(chattering=now.chattering / ratio)
        expected = 1.0 + weights.chattering * max(ratio - 0.95, 0.0) ** 2 + torque
        np.testing.assert_allclose(loss(theta, initial), expected, rtol=1e-9)
    assert float(now.chattering.min()) > 0, "the tiny rollouts chatter: the ratio is defined"
