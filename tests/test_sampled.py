"""`hexjax.sampled` (sample axis last) against the per-pose reference functions, vmapped.

States are random, on both assembly branches, with a plate whose COM is off its origin and
whose inertia is not diagonal, so that every term of the torque is exercised. The margins
are compared at poses past the workspace's edge too (some legs out of reach: the IK is
clipped there, in both); the motion where every leg reaches (elsewhere the crank speed of
a clipped leg is infinite).
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hexjax import dynamics, kinematics, sampled, workspace
from hexjax.jobs import convert

N_STATES = 256
# |x|, |y| ≤ 150 mm, |z| ≤ 60 mm, |angles| ≤ 14°: the workspace's edge and past it.
BOX = np.array([0.15, 0.15, 0.06, 0.25, 0.25, 0.25])
MOTION_RTOL = 1e-12  # relative to the largest |value| of a quantity over the states
MARGIN_ATOL = 1e-12
MIN_REACH = 1e-3  # least IK margin of a state whose motion is compared


def _states(seed: int):
    rng = np.random.default_rng(seed)
    pose = rng.uniform(-1, 1, (N_STATES, 6)) * BOX
    pose_dot = rng.normal(size=(N_STATES, 6)) * np.array([0.3] * 3 + [1.0] * 3)
    pose_ddot = rng.normal(size=(N_STATES, 6)) * np.array([3.0] * 3 + [10.0] * 3)
    return tuple(jnp.asarray(x) for x in (pose, pose_dot, pose_ddot))


def _lopsided(model: dynamics.Model, branch: int) -> dynamics.Model:
    """The model with an off-centre plate COM, a full plate inertia and the given branch."""
    inertia = np.diag(np.asarray(model.platform_inertia)) * np.array([1.0, 1.3, 0.8])
    inertia = np.diag(inertia) + 0.1 * np.min(inertia) * (np.ones((3, 3)) - np.eye(3))
    return model.replace(
        geometry=model.geometry.replace(branch=branch),
        platform_com=jnp.array([0.012, -0.02, 0.03]),
        platform_inertia=jnp.asarray(inertia),
        viscous_friction=jnp.asarray(0.02),
        coulomb_friction=jnp.asarray(0.05),
    )


@pytest.mark.parametrize("branch", [1, -1])
def test_crank_motion_matches_joint_motion_and_inverse_dynamics(model, branch):
    model = _lopsided(model, branch)
    pose, pose_dot, pose_ddot = _states(branch + 2)
    reach = np.min(jax.vmap(lambda p: kinematics.ik_margin(model.geometry, p))(pose), axis=1)
    inside = reach > MIN_REACH
    assert np.sum(inside) > N_STATES / 2, "most states reachable"
    q, q_dot, q_ddot = jax.vmap(lambda *x: kinematics.joint_motion(model.geometry, *x))(
        pose, pose_dot, pose_ddot
    )
    tau = jax.vmap(lambda *x: dynamics.inverse_dynamics(model, *x))(pose, pose_dot, pose_ddot)
    batch = jax.jit(sampled.crank_motion)(model, pose.T, pose_dot.T, pose_ddot.T)
    for name, expected in zip(sampled.CrankMotion._fields, (q, q_dot, q_ddot, tau), strict=True):
        expected, got = np.asarray(expected)[inside], np.asarray(getattr(batch, name)).T[inside]
        assert np.all(np.isfinite(got)), name
        scale = np.max(np.abs(expected))
        np.testing.assert_allclose(got, expected, rtol=0, atol=MOTION_RTOL * scale, err_msg=name)


@pytest.mark.parametrize("branch", [1, -1])
def test_pose_margins_match_workspace(config, branch):
    geom = convert.geometry(config).replace(branch=branch)
    limits = convert.pose_limits(config)
    pose, _, _ = _states(branch + 5)
    expected = jax.vmap(lambda p: workspace.pose_margins(geom, limits, p))(pose)
    got = jax.jit(sampled.pose_margins)(geom, limits, pose.T)
    feasible = np.all(np.stack([np.asarray(m) > 0 for m in expected]), axis=0)
    reach = np.asarray(expected.reach)
    assert np.any(reach < 0) and np.any(reach > 0), "reachable and unreachable poses"
    if branch == 1:  # the default limits are met on the default branch only
        assert 0 < np.mean(feasible) < 1, "feasible and infeasible poses"
    for name in workspace.LIMIT_NAMES:
        np.testing.assert_allclose(
            getattr(got, name), getattr(expected, name), rtol=0, atol=MARGIN_ATOL, err_msg=name
        )
