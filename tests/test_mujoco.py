"""The MJCF model against the analytic dynamics and kinematics; MJX against MuJoCo CPU.

MuJoCo C runs the Newton solver here; the MJX plant and its CPU twin run CG (the plant's
default, see `hexjax.mjx.plant`). Every test carries a timeout: a solver must never hang CI.
"""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco import mjx

from hexjax.mechanism import dynamics as D
from hexjax.mechanism import integrate
from hexjax.mechanism.kinematics import forward_kinematics, ik_margin, inverse_kinematics
from hexjax.mjx import mjcf
from hexjax.mjx import plant as P

from .helpers import random_feasible_poses

INNER_BOX = np.array([[-0.03, 0.03]] * 2 + [[-0.02, 0.02]] + [[-np.radians(5), np.radians(5)]] * 3)
MIN_MARGIN = 0.05  # least IK margin of a test pose
DT = 1e-3  # s, MuJoCo and RK4 step

HOLD_TOL = 0.01  # holding torques, relative to the largest of the pose
HOLD_RESIDUAL_TOL = 1e-9  # N·m, least-squares residual of [B Jᵀ_eq][τ; λ] = qfrc_inverse
# plate position m and angles rad, MuJoCo against the analytic model over 0.2 s, by MuJoCo's
# integrator: semi-implicit Euler leads the motion by about half a step; RK4 is the model's own
TRACK_TOL = {"implicitfast": (0.5e-3, np.radians(0.1)), "RK4": (1e-6, np.radians(2e-5))}
LOOP_VIOLATION_TOL = 20e-6  # m, over 1 s of PD-held motion
FK_PER_VIOLATION = 20.0  # |FK(q) − plate pose| per m of loop violation (m/m and rad/m·r_p)
MJX_TOL = 1e-7  # m and rad, MJX against MuJoCo CPU after MJX_STEPS
MJX_STEPS = 30
PLATE_ROWS = 200  # rows of every plate-pose read-out: the longest, the 0.2 s open loop


@pytest.fixture(scope="module")
def plant(config, model):
    return P.make_hexapod(model, config.servo.torque_limit)


@pytest.fixture(scope="module")
def mj_model(config, model):
    """MuJoCo C model, Newton solver, dense constraint Jacobian."""
    m = mujoco.MjModel.from_xml_string(mjcf.build(model, config.servo.torque_limit))
    m.opt.jacobian = mujoco.mjtJacobian.mjJAC_DENSE
    return m


@pytest.fixture(scope="module")
def poses(model):
    poses = random_feasible_poses(24, seed=11, box=INNER_BOX)
    margins = jax.vmap(lambda p: ik_margin(model.geometry, p))(poses)
    assert np.min(margins) > MIN_MARGIN, "IK margin of the test poses"
    return poses


@jax.jit
def _qpos(plant, poses):
    """(n, nq) qpos rows of (n, 6) poses; called with the module's `poses` only (one compile)."""
    return jax.vmap(P.qpos_at_pose, (None, 0))(plant, poses)


@jax.jit
def _read_plate_poses(plant, template, qpos):
    return jax.vmap(lambda q: P.plate_pose(plant, template.replace(qpos=q)))(qpos)


def _plate_poses(plant, qpos):
    """(n, 6) plate poses read off (n, nq) qpos rows by the plant's sensor, n ≤ `PLATE_ROWS`:
    padded to that many rows, so that every call runs one compiled program."""
    qpos = np.asarray(qpos)
    padded = np.concatenate([qpos, np.repeat(qpos[-1:], PLATE_ROWS - len(qpos), axis=0)])
    template = mjx.make_data(plant.model)
    return np.asarray(_read_plate_poses(plant, template, jnp.asarray(padded)))[: len(qpos)]


def _loop_violation(m, d) -> float:
    """Largest distance, m, between a rod end and its platform joint, at d.qpos."""
    mujoco.mj_kinematics(m, d)
    gaps = []
    for e in range(m.neq):
        ends = [
            d.xpos[body] + d.xmat[body].reshape(3, 3) @ m.eq_data[e, 3 * k : 3 * k + 3]
            for k, body in enumerate((m.eq_obj1id[e], m.eq_obj2id[e]))
        ]
        gaps.append(np.linalg.norm(ends[0] - ends[1]))
    return max(gaps)


@pytest.mark.timeout(120)
def test_model_matches_config(config, mj_model):
    inertia = config.inertia
    m = mj_model
    plate = m.body("plate").id
    assert m.nu == 6 and m.neq == 6, "six servos and six loop closures"
    np.testing.assert_allclose(m.body_mass[plate], inertia.platform_mass, err_msg="plate mass")
    np.testing.assert_allclose(
        m.body_inertia[plate], inertia.platform_inertia, err_msg="plate inertia"
    )
    crank, shaft = m.body("crank1").id, m.joint("crank1")
    axis_inertia = m.body_inertia[crank][0] + inertia.crank_mass * inertia.crank_com**2
    np.testing.assert_allclose(axis_inertia, inertia.crank_inertia, err_msg="crank inertia")
    np.testing.assert_allclose(shaft.armature, inertia.rotor_inertia, err_msg="rotor inertia")
    total = inertia.platform_mass + 6 * (inertia.crank_mass + inertia.rod_mass)
    np.testing.assert_allclose(np.sum(m.body_mass), total, err_msg="total moving mass")


@pytest.mark.timeout(60)
def test_written_file_loads(config, model, tmp_path):
    path = mjcf.write(model, config.servo.torque_limit, tmp_path / "out")
    m = mujoco.MjModel.from_xml_path(str(path))
    assert (m.nq, m.nv, m.nu) == (37, 30, 6), "hinge ×6 + ball ×6 + free: nq, nv; six motors"


@pytest.mark.timeout(120)
def test_qpos_at_pose_closes_every_loop(plant, poses):
    def check(pose):
        data = P.init_data(plant, pose)
        return P.loop_violation(plant, data), P.plate_pose(plant, data)

    violation, reported = jax.jit(jax.vmap(check))(poses)
    assert np.max(violation) < 1e-12, f"loop violation at qpos_at_pose: {np.max(violation):.2e} m"
    np.testing.assert_allclose(reported, poses, atol=1e-12, err_msg="plate_pose(qpos_at_pose)")


@pytest.mark.timeout(120)
def test_holding_torques_match_mj_inverse(model, plant, mj_model, poses):
    """(a) mj_inverse at rest: open-chain forces; [B Jᵀ_eq][τ; λ] = qfrc_inverse splits them."""
    m, d = mj_model, mujoco.MjData(mj_model)
    zeros = jnp.zeros_like(poses)
    expected = np.asarray(
        jax.jit(jax.vmap(D.inverse_dynamics, (None, 0, 0, 0)))(model, poses, zeros, zeros)
    )
    worst = 0.0
    for qpos, tau in zip(np.asarray(_qpos(plant, poses)), expected, strict=True):
        d.qpos[:], d.qvel[:], d.qacc[:] = qpos, 0.0, 0.0
        mujoco.mj_inverse(m, d)
        moment = np.zeros((m.nu, m.nv))
        mujoco.mju_sparse2dense(
            moment, d.actuator_moment, d.moment_rownnz, d.moment_rowadr, d.moment_colind
        )
        equality = d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        loop_jacobian = d.efc_J.reshape(d.nefc, m.nv)[equality]
        system = np.concatenate([moment.T, loop_jacobian.T], axis=1)
        assert np.linalg.matrix_rank(system) == system.shape[1], "rank of [B Jᵀ_eq]"
        solution = np.linalg.lstsq(system, d.qfrc_inverse, rcond=None)[0]
        residual = np.max(np.abs(system @ solution - d.qfrc_inverse))
        assert residual < HOLD_RESIDUAL_TOL, f"least-squares residual {residual:.2e} N·m"
        worst = max(worst, np.max(np.abs(solution[: m.nu] - tau)) / np.max(np.abs(tau)))
    print(f"holding torques at {len(poses)} poses: worst relative difference {worst:.2e}")
    assert worst < HOLD_TOL, f"holding torques, MuJoCo against analytic: {worst:.2e} relative"


def _torque_history(model, pose, steps, seed):
    """(steps, 6) holding torque at `pose` plus small sines of 2–6 Hz, N·m."""
    rng = np.random.default_rng(seed)
    hold = np.asarray(D.inverse_dynamics(model, pose, jnp.zeros(6), jnp.zeros(6)))
    times = np.arange(steps)[:, None] * DT
    amplitude, frequency = rng.uniform(-0.15, 0.15, 6), rng.uniform(2.0, 6.0, 6)
    return hold + amplitude * np.sin(2 * np.pi * frequency * times)


@pytest.mark.timeout(120)
@pytest.mark.parametrize("integrator", sorted(TRACK_TOL))
def test_open_loop_motion_matches_analytic(config, model, plant, poses, integrator):
    """(b) Same start at rest, same torques for 0.2 s: MuJoCo's plate follows the RK4 model."""
    steps, pose = 200, poses[0]
    torques = _torque_history(model, pose, steps, seed=12)
    analytic = jax.jit(lambda u: integrate.rollout(model, integrate.State(pose, 0 * pose), u, DT))(
        jnp.asarray(torques)
    )
    xml = mjcf.build(model, config.servo.torque_limit, integrator=integrator)
    m = mujoco.MjModel.from_xml_string(xml)
    m.opt.jacobian = mujoco.mjtJacobian.mjJAC_DENSE
    d = mujoco.MjData(m)
    d.qpos[:] = np.asarray(_qpos(plant, poses))[0]
    qpos = []
    for tau in torques:
        d.ctrl[:] = tau
        mujoco.mj_step(m, d)
        qpos.append(d.qpos.copy())
    error = np.abs(_plate_poses(plant, np.array(qpos)) - np.asarray(analytic.pose[1:]))
    motion = np.max(np.abs(np.asarray(analytic.pose) - np.asarray(pose)), axis=0)
    position_error, angle_error = np.max(error[:, :3]), np.max(error[:, 3:])
    print(
        f"open loop 0.2 s, {integrator}: plate moved {motion[:3].max() * 1e3:.2f} mm, "
        f"{np.degrees(motion[3:].max()):.2f} deg; MuJoCo − analytic {position_error:.3e} m, "
        f"{np.degrees(angle_error):.3e} deg"
    )
    position_tol, angle_tol = TRACK_TOL[integrator]
    assert motion[:3].max() > 1e-3 or motion[3:].max() > np.radians(1), "the plate moves"
    assert position_error < position_tol, f"plate position error {position_error:.2e} m"
    assert angle_error < angle_tol, f"plate angle error {np.degrees(angle_error):.3e} deg"


@pytest.mark.timeout(120)
def test_plate_pose_is_forward_kinematics_of_cranks(model, plant, mj_model, config):
    """(c) Over 1 s of PD-held motion, the plate MuJoCo reports is FK of its crank angles."""
    geom, steps = model.geometry, 1000
    times = np.arange(steps) * DT
    # Reference: a 1 Hz sway of 10 mm and 3° on every axis, by IK.
    sway = np.array([0.01, 0.01, 0.01, np.radians(3), np.radians(3), np.radians(3)])
    reference = jnp.asarray(np.sin(2 * np.pi * times)[:, None] * sway[None, :])
    q_ref = np.asarray(jax.jit(jax.vmap(lambda x: inverse_kinematics(geom, x)))(reference))
    hold = np.asarray(D.inverse_dynamics(model, jnp.zeros(6), jnp.zeros(6), jnp.zeros(6)))
    # Under gravity and constant torques the platform is unstable (negative joint-space stiffness
    # ~130 N·m/rad with the default config): the PD stiffness must exceed it.
    stiffness, damping = 500.0, 2.0  # N·m/rad, N·m·s/rad
    m, d = mj_model, mujoco.MjData(mj_model)
    crank_qpos = np.array(plant.crank_qpos)
    crank_dof = np.array(plant.crank_dof)
    violation, qpos = 0.0, []
    for k in range(steps):
        q, q_dot = d.qpos[crank_qpos], d.qvel[crank_dof]
        d.ctrl[:] = hold + stiffness * (q_ref[k] - q) - damping * q_dot
        mujoco.mj_step(m, d)
        violation = max(violation, _loop_violation(m, d))
        if k % 50 == 49:
            qpos.append(d.qpos.copy())
    qpos = np.array(qpos)
    reported = _plate_poses(plant, qpos)
    fk = jax.jit(jax.vmap(lambda q, x: forward_kinematics(geom, q, x)))
    solved, info = fk(jnp.asarray(qpos[:, crank_qpos]), jnp.asarray(reported))
    assert np.all(np.asarray(info.converged)), "FK converged"
    error = np.abs(np.asarray(solved) - reported)
    position_error = np.max(error[:, :3])
    angle_error = np.max(error[:, 3:]) * config.geometry.platform_radius
    print(
        f"1 s PD-held motion: loop violation {violation * 1e6:.3f} µm; |FK(q) − plate| "
        f"{position_error * 1e6:.3f} µm, angles {np.degrees(np.max(error[:, 3:])):.2e} deg"
    )
    assert violation < LOOP_VIOLATION_TOL, f"loop violation {violation * 1e6:.2f} µm"
    bound = FK_PER_VIOLATION * violation
    assert position_error < bound, f"FK position {position_error:.2e} m vs violation bound"
    assert angle_error < bound, f"FK angles × r_p {angle_error:.2e} m vs violation bound"


@pytest.mark.timeout(300)
def test_mjx_matches_mujoco_cpu(model, plant, poses):
    """(d) A vmapped MJX rollout (batch 2) against MuJoCo C with the same solver options."""
    starts = poses[:2]
    torques = np.stack(
        [_torque_history(model, x, MJX_STEPS, seed=20 + i) for i, x in enumerate(starts)]
    )

    def rollout(start, tau_sequence):
        def body(data, tau):
            data = P.step(plant, data, tau)
            return data, P.plate_pose(plant, data)

        return jax.lax.scan(body, P.init_data(plant, start), tau_sequence)[1]

    mjx_poses = np.asarray(jax.jit(jax.vmap(rollout))(starts, jnp.asarray(torques)))
    m, d = plant.mj_model, mujoco.MjData(plant.mj_model)
    worst = 0.0
    starts_qpos = np.asarray(_qpos(plant, poses))[:2]
    for qpos0, tau_sequence, expected in zip(starts_qpos, torques, mjx_poses, strict=True):
        mujoco.mj_resetData(m, d)
        d.qpos[:] = qpos0
        qpos = []
        for tau in tau_sequence:
            d.ctrl[:] = tau
            mujoco.mj_step(m, d)
            qpos.append(d.qpos.copy())
        worst = max(worst, np.max(np.abs(_plate_poses(plant, np.array(qpos)) - expected)))
    print(f"MJX against MuJoCo CPU over {MJX_STEPS} steps: {worst:.2e} (m, rad)")
    assert worst < MJX_TOL, f"plate pose, MJX against MuJoCo CPU: {worst:.2e}"
