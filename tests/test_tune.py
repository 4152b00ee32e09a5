"""Gradient tuning of the ASMC: gradients against finite differences (forward and reverse mode,
the checkpointed scan), finite over 10 s, the loss going down, a diverging candidate, the
tuned file through `simulate`, the chattering hinge, and a resumed tuning ending where an
uninterrupted one does."""

import typing

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest
import yaml

from hexjax.config import TunedName, convert, with_overlay
from hexjax.control import tuning as tune
from hexjax.errors import ConfigError
from hexjax.jobs import simulate as simulate_job
from hexjax.jobs import tune as job

from .helpers import DEFAULT_CONFIG

# A knee below 1 puts the chattering hinge on at the start, so that the tests below see it.
SMALL = {
    "duration_s": 0.1,
    "training": ["tune/multisine-heavy", "tune/multisine-friction"],
    "chattering_margin": 0.95,
}
FD_STEP = 1e-4  # in log-parameters
FD_TOL = 2e-4  # relative to the largest derivative compared
DIRECTIONS = 2  # random directions of the forward-mode check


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
    """θ off the initial point."""
    return tuning.theta + jnp.linspace(-0.15, 0.2, tuning.theta.shape[0])


def _central_differences(loss, theta, directions):
    """(k,) central differences of `loss` at θ along each of the (k, n) directions."""
    return np.array(
        [
            (loss(theta + FD_STEP * d) - loss(theta - FD_STEP * d)) / (2 * FD_STEP)
            for d in directions
        ]
    )


@pytest.fixture(scope="module")
def pushforward(small):
    """Jitted ``(θ, reference, (k, n) tangents) ↦ (loss, (k,) derivatives along the tangents,
    (per-scenario losses, metrics at θ))`` of the small problem: the value from the forward-mode
    pass itself, so that the tests below share one compiled program."""

    def both(theta, initial, tangents):
        loss = lambda th: small.loss_of(th, initial)
        push = lambda tangent: jax.jvp(loss, (theta,), (tangent,), has_aux=True)
        return jax.vmap(push, out_axes=(None, 0, None))(tangents)

    return jax.jit(both)


def _directions(tuning):
    """(DIRECTIONS, n) random unit vectors in θ: a wrong component of the gradient shows in
    every direction that weighs it, as in `jax.test_util.check_jvp`."""
    n = tuning.theta.shape[0]
    d = jax.random.normal(jax.random.key(0), (DIRECTIONS, n), tuning.theta.dtype)
    return d / jnp.linalg.norm(d, axis=1, keepdims=True)


def _start(tuning, pushforward):
    """The training scenarios' metrics at the initial θ, the reference of the loss."""
    unit = tune.unit_metrics(len(tuning.titles), tuning.theta.dtype)
    return pushforward(tuning.theta, unit, _directions(tuning))[2][1]


@pytest.mark.timeout(300)
def test_forward_derivatives_match_central_differences(small, pushforward):
    directions, initial = _directions(small), _start(small, pushforward)
    theta = _away_from_the_start(small)
    loss = lambda th: pushforward(th, initial, directions)[0]
    numeric = _central_differences(loss, theta, directions)
    forward = np.asarray(pushforward(theta, initial, directions)[1])
    scale = np.max(np.abs(numeric))
    assert scale > 1e-3, "the loss moves with the parameters"
    np.testing.assert_allclose(forward, numeric, rtol=0, atol=FD_TOL * scale)


@pytest.mark.expensive  # compiling the reverse pass of the scan body takes minutes on 2 cores
@pytest.mark.timeout(1200)
def test_reverse_checkpointed_gradient_matches_central_differences(config):
    tuning = _tuning(config, gradient="reverse", checkpoint_chunk=20)
    theta, loss = _away_from_the_start(tuning), _loss(tuning)
    basis = np.eye(theta.shape[0])
    numeric = _central_differences(jax.jit(loss), theta, basis)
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


def test_chattering_hinge_is_zero_below_the_margin_and_squared_above(config, small, pushforward):
    directions, now = _directions(small), _start(small, pushforward)
    spec = with_overlay(config, {"tune": SMALL}).tune
    margin, weight = spec.chattering_margin, spec.chattering_weight
    torque = spec.torque_weight * now.excess / small.batch.scenario.torque_limit**2
    for ratio in (0.5, 0.95, 1.0, 1.3):  # chattering / chattering₀, against the margin
        initial = now._replace(chattering=now.chattering / ratio)
        each = pushforward(small.theta, initial, directions)[2][0]
        expected = 1.0 + weight * max(ratio - margin, 0.0) ** 2 + torque
        np.testing.assert_allclose(each, expected, rtol=1e-9)
    assert float(now.chattering.min()) > 0, "the tiny rollouts chatter: the ratio is defined"


@pytest.mark.parametrize("shape", [(7,), (7, 6)])
def test_fixed_parameters_never_move_and_are_left_out_of_the_clip(shape):
    fixed = ("switching_gain", "boundary_layer")
    rows = [i for i, (_, name) in enumerate(tune.TUNED) if name in fixed]
    opt = tune.optimizer(0.1, 4, 1.0, fixed)
    theta = jnp.zeros(shape)
    state = opt.init(theta)
    grads = jax.random.normal(jax.random.key(0), (3, *shape))
    moved = theta
    for grad in grads:
        updates, state = opt.update(grad.at[jnp.asarray(rows)].set(1e6), state, moved)
        moved = optax.apply_updates(moved, updates)
    np.testing.assert_array_equal(moved[jnp.asarray(rows)], 0.0, err_msg="held at the start")
    free = tune.optimizer(0.1, 4, 1.0)
    state, expected = free.init(theta), theta
    for grad in grads:  # the same steps without the held rows' gradient, nor their norm
        updates, state = free.update(grad.at[jnp.asarray(rows)].set(0.0), state, expected)
        expected = optax.apply_updates(expected, updates)
    np.testing.assert_allclose(moved, expected, rtol=1e-12, atol=1e-15)
    assert np.all(np.abs(np.delete(np.asarray(moved), rows, axis=0)) > 0), "the others move"
    with pytest.raises(ValueError, match="gain"):
        tune.optimizer(0.1, 4, 1.0, ("gain",))


def test_the_configs_names_of_held_parameters_are_the_tuned_ones():
    assert typing.get_args(TunedName) == tuple(name for _, name in tune.TUNED)


@pytest.mark.parametrize("constrained", [False, True])
def test_the_tuned_theta_is_the_best_evaluated_one_unless_a_constraint_moves_the_loss(constrained):
    # sgd at a rate of 2.5 on (θ − 1)² overshoots further each step: the losses rise from the
    # start, so the best evaluated θ stays the start; with a constraint (whose multipliers
    # change the loss between steps) the tuned θ is the last evaluated.
    reference = tune.unit_metrics(1, jnp.float64)
    constraint = tune.Constraint(jnp.asarray(1e3), jnp.asarray(1.0)) if constrained else None

    def loss_of(theta, initial, multipliers=None):
        value = jnp.sum((theta - 1.0) ** 2)
        return value, (value[None], tune.Metrics(value[None], jnp.zeros(1), jnp.zeros(1)))

    opt = optax.sgd(2.5)
    step = tune.make_step(loss_of, opt, "reverse", constraint)
    state, thetas, losses = tune.init(jnp.zeros(1), opt, reference), [], []
    for _ in range(4):
        thetas.append(state.theta)
        state, info = step(state)
        losses.append(float(info["loss"]))
    assert np.all(np.diff(losses) > 0), f"the losses rise: {losses}"
    expected = thetas[-1] if constrained else thetas[0]
    np.testing.assert_array_equal(state.best, expected)
    assert float(state.best_loss) == (losses[-1] if constrained else losses[0])


def test_the_rate_rises_from_a_tenth_of_its_peak_over_the_warmup_and_decays_back():
    rates = np.array([float(tune.schedule(0.8, 20, 3)(i)) for i in range(21)])
    np.testing.assert_allclose(rates[:4], [0.08, 0.32, 0.56, 0.8], rtol=1e-12)
    assert np.all(np.diff(rates[3:]) < 0) and rates[-1] == pytest.approx(0.08, rel=1e-12)
    cosine = optax.cosine_decay_schedule(0.8, 20, alpha=0.1)  # no warmup: the plain cosine
    np.testing.assert_allclose(
        [float(tune.schedule(0.8, 20)(i)) for i in range(21)],
        [float(cosine(i)) for i in range(21)],
        rtol=1e-12,
    )
    with pytest.raises(ValueError, match="warmup_steps = 20: must be ≥ 0 and < steps = 20"):
        tune.schedule(0.8, 20, 20)


@pytest.mark.parametrize("momentum, kept", [(0.0, 1.0), (0.9, 1 / 19)])
def test_momentum_sets_how_much_of_the_last_gradients_direction_a_step_keeps(momentum, kept):
    # adam after a gradient g and then −g: m̂ = (β1 (1 − β1) − (1 − β1)) g / (1 − β1²), so
    # the second step is rate · (1 − β1) / (1 + β1) against g's sign: all of it without
    # momentum, 1/19 of it at β1 = 0.9 (v̂ = g², the clip scaling both gradients alike).
    opt = tune.optimizer(0.5, 10, 1.0, momentum=momentum)
    grad = jnp.linspace(-1.0, 1.0, len(tune.TUNED)).at[3].set(0.5)
    state = opt.init(jnp.zeros_like(grad))
    _, state = opt.update(grad, state)
    second, _ = opt.update(-grad, state)
    rate = float(tune.schedule(0.5, 10)(1))
    np.testing.assert_allclose(second, rate * kept * jnp.sign(grad), rtol=1e-6)


def test_the_jobs_optimizer_takes_the_warmup_and_epsilon_of_the_config(config):
    """The first step of `hexjax tune`'s optimizer is adam's: the rate times g / (|g| + ε) in
    every coordinate, at a tenth of the peak after a warmup, at the peak without."""
    grad = jnp.linspace(-1.0, 1.0, len(tune.TUNED)).at[3].set(0.5)
    clipped = grad / jnp.linalg.norm(grad)  # clip_by_global_norm at 1
    for warmup, first in ((0.0, 0.6), (0.15, 0.06)):
        for epsilon in (1e-12, 0.1):
            section = {"learning_rate": 0.6, "warmup_fraction": warmup, "epsilon": epsilon}
            opt = job.optimizer(with_overlay(config, {"tune": section}).tune, 20)
            update, _ = opt.update(grad, opt.init(jnp.zeros_like(grad)))
            expected = -first * clipped / (jnp.abs(clipped) + epsilon)
            np.testing.assert_allclose(update, expected, rtol=1e-6)  # the schedule in float32


def test_a_parameter_whose_gradient_is_below_epsilon_barely_moves():
    """Adam's step is the rate whatever the gradient's size: ε below it makes a parameter the
    loss barely sees (the adaptive rates' ∂L/∂log α ~ 1e-6) move by ~ rate · g / ε instead."""
    grad = jnp.full(len(tune.TUNED), 0.3).at[0].set(1e-6)
    for epsilon, moved in ((1e-8, 0.99), (1e-3, 1e-3)):
        opt = tune.optimizer(1.0, 20, 1.0, epsilon=epsilon)
        update, _ = opt.update(grad, opt.init(jnp.zeros_like(grad)))
        assert abs(float(update[0])) == pytest.approx(moved, rel=0.01), epsilon
        np.testing.assert_allclose(update[1:], -1.0 / (1 + epsilon / 0.3), rtol=1e-9)


@pytest.mark.parametrize(
    "section, named",
    [
        ({"warmup_fraction": 1.0}, "tune.warmup_fraction = 1.0: must be >= 0 and < 1"),
        ({"warmup_fraction": -0.1}, "tune.warmup_fraction = -0.1: must be >= 0 and < 1"),
        ({"momentum": 1.0}, "tune.momentum = 1.0: must be >= 0 and < 1"),
    ],
)
def test_a_schedule_setting_out_of_its_range_is_refused_by_name(config, section, named):
    with pytest.raises(ConfigError, match=named):
        with_overlay(config, {"tune": section})
