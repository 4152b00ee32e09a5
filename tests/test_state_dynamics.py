"""`hexjax.mechanism.state_dynamics` (closed form, states last) against the autodiff Kane form
of `hexjax.mechanism.dynamics`, per state under vmap: every term and the forward dynamics, on
both assembly branches, with an off-centre plate COM, a full plate inertia and per-servo
friction; and a batch of plants, one a state."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hexjax.mechanism import dynamics, kinematics, state_dynamics

N_STATES = 128
BOX = np.array([0.06, 0.06, 0.03, 0.15, 0.15, 0.15])
RTOL = 1e-12  # relative to a term's largest |value| over the states


def _states(seed):
    rng = np.random.default_rng(seed)
    pose = rng.uniform(-1, 1, (N_STATES, 6)) * BOX
    pose_dot = rng.normal(size=(N_STATES, 6)) * np.array([0.3] * 3 + [1.0] * 3)
    tau = rng.normal(size=(N_STATES, 6))
    return tuple(jnp.asarray(x) for x in (pose, pose_dot, tau))


def _lopsided(model, branch):
    inertia = np.diag([0.011, 0.013, 0.008]) + 0.001 * (np.ones((3, 3)) - np.eye(3))
    return model.replace(
        geometry=model.geometry.replace(branch=branch),
        platform_com=jnp.array([0.012, -0.02, 0.03]),
        platform_inertia=jnp.asarray(inertia),
        viscous_friction=jnp.linspace(0.01, 0.03, 6),
        coulomb_friction=jnp.asarray(0.05),
    )


def _close(got, expected, name):
    expected = np.asarray(expected)
    scale = np.max(np.abs(expected))
    np.testing.assert_allclose(np.asarray(got), expected, rtol=0, atol=RTOL * scale, err_msg=name)


@pytest.mark.parametrize("branch", [1, -1])
def test_terms_and_acceleration_match_the_kane_form(model, branch):
    model = _lopsided(model, branch)
    pose, pose_dot, tau = _states(branch + 5)
    reach = jax.vmap(lambda p: kinematics.ik_margin(model.geometry, p))(pose)
    assert np.all(reach > 0), "every state reachable"
    want = jax.vmap(lambda x, v: dynamics.task_space(model, x, v))(pose, pose_dot)
    got = jax.jit(state_dynamics.terms)(model, pose.T, pose_dot.T)
    last = lambda x: np.moveaxis(np.asarray(x), -1, 0)
    _close(last(got.jacobian), want.jacobian, "jacobian")
    _close(last(got.mass_matrix), want.mass_matrix, "mass matrix")
    _close(got.bias_forces.T, want.velocity_forces + want.gravity_forces, "bias forces")
    _close(got.crank_speeds.T, want.crank_speeds, "crank speeds")
    expected = jax.vmap(lambda x, v, t: dynamics.forward_dynamics(model, x, v, t, 0.3 * t))(
        pose, pose_dot, tau
    )
    batch = jax.jit(state_dynamics.pose_acceleration)(model, pose.T, pose_dot.T, tau.T, 0.3 * tau.T)
    _close(batch.T, expected, "pose acceleration")
    one = state_dynamics.pose_acceleration(model, pose[0], pose_dot[0], tau[0], 0.3 * tau[0])
    _close(one, expected[0], "one state")


def test_a_batch_of_plants_one_a_state(model):
    pose, pose_dot, tau = _states(3)
    masses = model.platform_mass * jnp.linspace(0.8, 1.3, N_STATES)
    expected = jax.vmap(
        lambda m, x, v, t: dynamics.forward_dynamics(model.replace(platform_mass=m), x, v, t)
    )(masses, pose, pose_dot, tau)
    plants = model.replace(platform_mass=masses)
    with jax.numpy_rank_promotion("allow"):
        batch = state_dynamics.pose_acceleration(plants, pose.T, pose_dot.T, tau.T)
    _close(batch.T, expected, "pose acceleration")
