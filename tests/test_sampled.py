"""`hexjax.mechanism.path_dynamics` (sample axis last) against the per-pose autodiff functions,
vmapped, and the pose margins of any sample axes against a NumPy/SciPy recomputation.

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
from scipy.spatial.transform import Rotation

from hexjax.config import convert
from hexjax.mechanism import dynamics, kinematics, path_dynamics, workspace
from hexjax.mechanism.geometry import (
    base_joints,
    crank_axes,
    crank_directions,
    platform_joints_local,
)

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
    batch = jax.jit(path_dynamics.crank_motion)(model, pose.T, pose_dot.T, pose_ddot.T)
    for name, expected in zip(
        path_dynamics.CrankMotion._fields, (q, q_dot, q_ddot, tau), strict=True
    ):
        expected, got = np.asarray(expected)[inside], np.asarray(getattr(batch, name)).T[inside]
        assert np.all(np.isfinite(got)), name
        scale = np.max(np.abs(expected))
        np.testing.assert_allclose(got, expected, rtol=0, atol=MOTION_RTOL * scale, err_msg=name)


def _numpy_margins(geom, limits, pose: np.ndarray) -> workspace.PoseMargins:
    """The margins of poses (N, 6) recomputed in NumPy and SciPy, each (N,): the IK by `asin`
    and `atan2` (thesis Eq. 2-24…2-27), rotations by SciPy, angles by `arctan2`, the type II
    measure by LAPACK's SVD."""
    shafts, local, axes = (
        np.asarray(f(geom)) for f in (base_joints, platform_joints_local, crank_axes)
    )
    beta = np.asarray(crank_directions(geom))
    a, s, h0 = (float(x) for x in (geom.crank_length, geom.rod_length, geom.home_height))

    def frames(p):
        rotation = Rotation.from_euler("ZYX", p[:, [5, 4, 3]]).as_matrix()  # (N, 3, 3)
        arms = np.einsum("nij,kj->nki", rotation, local)
        leg = p[:, None, :3] + np.array([0.0, 0.0, h0]) + arms - shafts
        m = 2 * a * leg[..., 2]
        n = 2 * a * (leg[..., 0] * np.cos(beta) + leg[..., 1] * np.sin(beta))
        ratio = (np.sum(leg**2, -1) + a**2 - s**2) / np.hypot(m, n)
        psi = np.arcsin(np.clip(ratio, -1, 1))
        q = np.angle(np.exp(1j * ((psi if geom.branch == 1 else np.pi - psi) - np.arctan2(n, m))))
        arm = np.stack([np.cos(q) * np.cos(beta), np.cos(q) * np.sin(beta), np.sin(q)], -1)
        rod = leg - a * arm
        crank = np.stack([np.sum(rod * v, -1) for v in (arm, axes, np.cross(axes, arm))], -1)
        plate = np.einsum("nji,nkj->nki", rotation, rod)
        return ratio, q, (crank, plate), rod / np.linalg.norm(rod, axis=-1, keepdims=True), arms

    ratio, q, joints, unit, arms = frames(pose)
    _, _, home, _, _ = frames(np.zeros((1, 6)))
    angle = lambda u, v: np.arctan2(np.linalg.norm(np.cross(u, v), axis=-1), np.sum(u * v, -1))
    cones = [np.asarray(limits.cone_limit[k]) - angle(joints[k], home[k]) for k in range(2)]
    plucker = np.concatenate([unit, np.cross(arms, unit) / float(limits.characteristic_length)], -1)
    sigma = np.linalg.svd(plucker, compute_uv=False)
    return workspace.PoseMargins(
        reach=1 - np.max(np.abs(ratio), axis=1),
        servo_angle=float(limits.angle_limit) - np.max(np.abs(q), axis=1),
        joint_cone=np.min(np.concatenate(cones, axis=1), axis=1),
        type2=sigma[:, -1] / sigma[:, 0] - float(limits.type2_threshold),
    )


@pytest.mark.parametrize("branch", [1, -1])
def test_pose_margins_match_a_numpy_reference(config, branch):
    """`workspace.pose_margins` of a (6, N) batch, of a (6, 16, 16) one, and of single poses
    (its case without a sample axis, vmapped) against `_numpy_margins`."""
    geom = convert.geometry(config).replace(branch=branch)
    limits = convert.pose_limits(config)
    pose, _, _ = _states(branch + 5)
    expected = _numpy_margins(geom, limits, np.asarray(pose))
    feasible = np.all(np.stack([m > 0 for m in expected]), axis=0)
    assert np.any(expected.reach < 0) and np.any(expected.reach > 0), "reachable and not"
    if branch == 1:  # the default limits are met on the default branch only
        assert 0 < np.mean(feasible) < 1, "feasible and infeasible poses"
    margins = jax.jit(workspace.pose_margins)
    got = {
        "(6, N)": margins(geom, limits, pose.T),
        "(6, 16, 16)": jax.tree.map(
            lambda m: m.reshape(-1), margins(geom, limits, pose.T.reshape(6, 16, 16))
        ),
        "(6,) vmapped": jax.jit(jax.vmap(workspace.pose_margins, (None, None, 0)))(
            geom, limits, pose
        ),
    }
    for shape, margin in got.items():
        for name in workspace.LIMIT_NAMES:
            np.testing.assert_allclose(
                getattr(margin, name),
                getattr(expected, name),
                rtol=0,
                atol=MARGIN_ATOL,
                err_msg=f"{name} of poses {shape}",
            )
