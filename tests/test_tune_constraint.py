"""Chattering held as a constraint by the augmented Lagrangian (`hexjax.control.tuning`): on a
problem whose constrained optimum and multiplier are known in closed form (KKT), the tuning
step finds both; the multiplier update; and `hexjax tune` builds the constraint from its config."""

import jax.numpy as jnp
import numpy as np
import optax
import pytest

from hexjax.config import convert, with_overlay
from hexjax.control import tuning
from hexjax.errors import ConfigError


def test_the_step_finds_the_constrained_optimum_and_its_multiplier():
    # min (θ − 3)² subject to chattering ratio θ ≤ 1 (scenario 0) and θ ≤ 2 (scenario 1):
    # the optimum θ* = 1, with λ0 = 2 (θ* − 3)·(−1) / (1/2) = 8 (the mean over S = 2 halves
    # each constraint's weight) and λ1 = 0 (not active).
    constraint = tuning.Constraint(limit=jnp.asarray(1.0), penalty=jnp.asarray(2.0))
    reference = tuning.Metrics(*(jnp.asarray([1.0, 0.5]) for _ in range(3)))

    def loss_of(theta, initial, multipliers=None):
        multipliers = jnp.zeros(2) if multipliers is None else multipliers
        ratio = jnp.stack([theta[0], theta[0] / 2]) * initial.chattering  # (2,)
        now = tuning.Metrics((theta[0] - 3) ** 2 * jnp.ones(2), ratio, jnp.zeros(2))
        violation = tuning.constraint_violation(now, initial, constraint)
        value = (theta[0] - 3) ** 2 + tuning.augmented_lagrangian(
            violation, multipliers, constraint.penalty
        )
        return value, (now.worst, now)

    opt = optax.sgd(0.05)
    step = tuning.make_step(loss_of, opt, "reverse", constraint)
    state = tuning.init(jnp.asarray([0.0]), opt, reference)
    for _ in range(600):
        state, _ = step(state)
    assert float(state.theta[0]) == pytest.approx(1.0, abs=1e-6)
    np.testing.assert_allclose(state.multipliers, [8.0, 0.0], atol=1e-5)
    # Without the multipliers (held at zero: the step passes none) the term is a plain
    # quadratic penalty: it stops between the two optima, breaking the constraint.
    penalty_only = tuning.make_step(loss_of, opt, "reverse")
    state = tuning.init(jnp.asarray([0.0]), opt, reference)
    for _ in range(600):
        state, _ = penalty_only(state)
    assert 1.2 < float(state.theta[0]) < 3.0
    np.testing.assert_array_equal(state.multipliers, [0.0, 0.0])


def test_multipliers_grow_where_violated_and_vanish_where_held():
    constraint = tuning.Constraint(jnp.asarray(1.05), jnp.asarray(10.0))
    initial = tuning.Metrics(jnp.ones(3), jnp.asarray([2.0, 2.0, 2.0]), jnp.zeros(3))
    now = tuning.Metrics(jnp.ones(3), jnp.asarray([2.5, 2.0, 1.0]), jnp.zeros(3))
    lam = jnp.asarray([1.0, 1.0, 0.2])
    # c = (1.25, 1.0, 0.5) − 1.05 = (0.2, −0.05, −0.55)
    np.testing.assert_allclose(
        tuning.updated_multipliers(lam, now, initial, constraint), [3.0, 0.5, 0.0], atol=1e-12
    )
    # The term is zero at λ = 0 on held constraints and its gradient in c is max(0, λ + ρc).
    held = tuning.augmented_lagrangian(jnp.asarray([-0.1, -1.0]), jnp.zeros(2), jnp.asarray(10.0))
    assert float(held) == 0.0


def test_the_config_builds_the_constraint_and_refuses_a_bad_limit(config):
    assert convert.tuning_constraint(config) is None
    cfg = with_overlay(config, {"tune": {"chattering_limit": 1.05, "constraint_penalty": 4}})
    held = convert.tuning_constraint(cfg)
    assert (float(held.limit), float(held.penalty)) == (1.05, 4.0)
    with pytest.raises(ConfigError, match="chattering_limit"):
        with_overlay(config, {"tune": {"chattering_limit": 0}})
