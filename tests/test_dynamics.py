"""Analytic dynamics against physical identities: power balance, virtual work, energy, inverses."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hexjax.mechanism import dynamics as D
from hexjax.mechanism import integrate
from hexjax.mechanism.joint_space import joint_space
from hexjax.mechanism.kinematics import ik_margin, inverse_kinematics, joint_motion
from hexjax.mechanism.rotations import euler_zyx_to_matrix

from .helpers import random_feasible_poses

# Poses well inside the workspace: |x|, |y| ≤ 30 mm, |z| ≤ 20 mm, |angles| ≤ 5°.
INNER_BOX = np.array([[-0.03, 0.03]] * 2 + [[-0.02, 0.02]] + [[-np.radians(5), np.radians(5)]] * 3)
MIN_MARGIN = 0.05  # least IK margin of a test pose
N_STATES = 32

INVERSE_TOL = 1e-9  # forward∘inverse dynamics, relative to the largest |Ẍ|
SYMMETRY_TOL = 1e-12  # mass matrix asymmetry, relative to its largest entry
LAGRANGE_TOL = 1e-12  # M_t and h against differentiating T and V directly, relative
POWER_TOL = 1e-6  # ∫ τ·q̇ dt against Δ(T + V), relative
VIRTUAL_WORK_TOL = 1e-8  # τ·δq against δV, relative
ENERGY_DRIFT_TOL = 1e-9  # free motion, RK4 at 1 ms over 1 s, relative to the kinetic energy
JOINT_SPACE_TOL = 1e-9  # M q̈ + C q̇ + G against τ − F, relative
RK4_ORDER_MIN = 3.8  # observed convergence order of the RK4 step

FRICTION = dict(
    viscous_friction=jnp.asarray(0.02),
    coulomb_friction=jnp.asarray(0.05),
    coulomb_speed=jnp.asarray(0.05),
)


@pytest.fixture(scope="module")
def states(model):
    """(N, 6) poses, velocities and accelerations of moderate size, and a check of reach."""
    poses = random_feasible_poses(N_STATES, seed=3, box=INNER_BOX)
    margins = jax.vmap(lambda p: ik_margin(model.geometry, p))(poses)
    assert np.min(margins) > MIN_MARGIN, "IK margin of the test poses"
    rng = np.random.default_rng(4)
    scale = np.array([0.1, 0.1, 0.1, 1.0, 1.0, 1.0])  # m/s, rad/s; m/s² and rad/s² ×10
    vel = jnp.asarray(rng.uniform(-1, 1, (N_STATES, 6)) * scale)
    acc = jnp.asarray(rng.uniform(-1, 1, (N_STATES, 6)) * 10 * scale)
    return poses, vel, acc


batched_mass_matrix = jax.jit(jax.vmap(D.mass_matrix, (None, 0)))
batched_inverse = jax.jit(jax.vmap(D.inverse_dynamics, (None, 0, 0, 0)))
batched_forward = jax.jit(jax.vmap(D.forward_dynamics, (None, 0, 0, 0, 0)))


def test_mass_matrix_symmetric_positive_definite(model, states):
    mass = np.asarray(batched_mass_matrix(model, states[0]))
    asymmetry = np.max(np.abs(mass - mass.transpose(0, 2, 1))) / np.max(np.abs(mass))
    assert asymmetry < SYMMETRY_TOL, f"mass matrix asymmetry {asymmetry:.2e}"
    smallest = np.min(np.linalg.eigvalsh(mass))
    assert smallest > 0, f"smallest mass-matrix eigenvalue {smallest:.3e}"


def _lagrangian_terms(model, pose, pose_dot):
    """M_t = ∂²T/∂Ẋ² and h = (∂²T/∂Ẋ∂X) Ẋ − ∂T/∂X + ∂V/∂X, literally, by autodiff of T and V."""
    mass = jax.hessian(D.kinetic_energy, argnums=2)(model, pose, pose_dot)
    mixed = jax.jacfwd(jax.grad(D.kinetic_energy, argnums=2), argnums=1)(model, pose, pose_dot)
    bias = (
        mixed @ pose_dot
        - jax.grad(D.kinetic_energy, argnums=1)(model, pose, pose_dot)
        + jax.grad(D.potential_energy, argnums=1)(model, pose)
    )
    return mass, bias


def test_mass_and_bias_equal_the_euler_lagrange_terms(model, states):
    poses, vel, _ = states
    mass, bias = jax.jit(jax.vmap(_lagrangian_terms, (None, 0, 0)))(model, poses, vel)
    fast_mass = batched_mass_matrix(model, poses)
    fast_bias = jax.jit(jax.vmap(D.bias_forces, (None, 0, 0)))(model, poses, vel)
    mass_error = np.max(np.abs(fast_mass - mass)) / np.max(np.abs(mass))
    bias_error = np.max(np.abs(fast_bias - bias)) / np.max(np.abs(bias))
    assert mass_error < LAGRANGE_TOL, f"mass_matrix against ∂²T/∂Ẋ², relative: {mass_error:.2e}"
    assert bias_error < LAGRANGE_TOL, f"bias_forces against Euler–Lagrange h: {bias_error:.2e}"


def test_plate_kinetic_energy_uses_the_angular_velocity(model, states):
    """A plate alone: T = ½ m |ṗ_c|² + ½ ωᵀ R I Rᵀ ω, with ω read off `Ṙ Rᵀ` by autodiff
    (the dynamics use the closed form `rotations.angular_velocity`)."""
    plate_only = model.replace(
        crank_inertia=jnp.asarray(0.0),
        rotor_inertia=jnp.asarray(0.0),
        rod_mass=jnp.asarray(0.0),
        platform_com=jnp.asarray([0.01, -0.02, 0.005]),
        platform_inertia=jnp.asarray(
            [[0.015, 0.001, 0.0], [0.001, 0.02, 0.002], [0.0, 0.002, 0.03]]
        ),
    )

    def direct(pose, pose_dot):
        rotation = euler_zyx_to_matrix(pose[3:])
        com = lambda x: x[:3] + euler_zyx_to_matrix(x[3:]) @ plate_only.platform_com
        com_velocity = jax.jvp(com, (pose,), (pose_dot,))[1]
        spin = jax.jvp(euler_zyx_to_matrix, (pose[3:],), (pose_dot[3:],))[1] @ rotation.T
        omega = jnp.array([spin[2, 1], spin[0, 2], spin[1, 0]])  # S(ω) = Ṙ Rᵀ
        inertia = rotation @ plate_only.platform_inertia @ rotation.T
        return 0.5 * plate_only.platform_mass * com_velocity @ com_velocity + 0.5 * (
            omega @ inertia @ omega
        )

    poses, vel, _ = states
    energy = jax.jit(jax.vmap(D.kinetic_energy, (None, 0, 0)))(plate_only, poses, vel)
    np.testing.assert_allclose(
        energy, jax.vmap(direct)(poses, vel), rtol=1e-13, err_msg="plate kinetic energy"
    )


def test_forward_dynamics_inverts_inverse_dynamics(model, states):
    model = model.replace(**FRICTION)
    poses, vel, acc = states
    tau = batched_inverse(model, poses, vel, acc)
    # A disturbance adds to the actuator torque: (τ − d) with disturbance d gives the same Ẍ.
    dist = jnp.asarray(np.random.default_rng(5).uniform(-0.5, 0.5, tau.shape))
    recovered = batched_forward(model, poses, vel, tau - dist, dist)
    error = np.max(np.abs(recovered - acc)) / np.max(np.abs(acc))
    assert error < INVERSE_TOL, f"forward(inverse(Ẍ)) − Ẍ, relative: {error:.2e}"


def test_friction_adds_at_the_cranks(model, states):
    poses, vel, acc = states
    rough = model.replace(**FRICTION)
    extra = batched_inverse(rough, poses, vel, acc) - batched_inverse(model, poses, vel, acc)
    q_dot = jax.vmap(lambda x, v: joint_motion(model.geometry, x, v, jnp.zeros(6))[1])(poses, vel)
    expected = jax.vmap(D.friction_torque, (None, 0))(rough, q_dot)
    np.testing.assert_allclose(extra, expected, atol=1e-12, err_msg="friction torque F(q̇)")


def _smooth_trajectory(start, amplitude, frequency, phase, t):
    """(6,) pose at time t: a start pose plus a sum of sines per axis."""
    return start + jnp.sum(amplitude * jnp.sin(frequency * t + phase), axis=-1)


def test_power_balance_along_random_trajectory(model):
    rng = np.random.default_rng(6)
    start = jnp.asarray([0.005, -0.005, 0.0, 0.01, -0.01, 0.02])
    lengths = np.array([0.01, 0.01, 0.01, 0.05, 0.05, 0.05])[:, None]  # m, rad per term
    amplitude = jnp.asarray(rng.uniform(0.3, 1.0, (6, 3)) * lengths)
    frequency = jnp.asarray(rng.uniform(2.0, 8.0, (6, 3)))  # rad/s
    phase = jnp.asarray(rng.uniform(0, 2 * np.pi, (6, 3)))
    times = jnp.linspace(0.0, 1.0, 4001)

    def sample(t):
        path = lambda s: _smooth_trajectory(start, amplitude, frequency, phase, s)
        pose, pose_dot = jax.jvp(path, (t,), (jnp.ones_like(t),))
        pose_ddot = jax.jvp(lambda s: jax.jvp(path, (s,), (1.0,))[1], (t,), (1.0,))[1]
        tau = D.inverse_dynamics(model, pose, pose_dot, pose_ddot)
        q_dot = joint_motion(model.geometry, pose, pose_dot, pose_ddot)[1]
        energy = D.kinetic_energy(model, pose, pose_dot) + D.potential_energy(model, pose)
        return tau @ q_dot, energy, jnp.min(ik_margin(model.geometry, pose))

    power, energy, margin = jax.jit(jax.vmap(sample))(times)
    assert np.min(margin) > MIN_MARGIN, "IK margin along the trajectory"
    h = float(times[1] - times[0])  # composite Simpson's rule
    work = h / 3 * (power[0] + 4 * jnp.sum(power[1:-1:2]) + 2 * jnp.sum(power[2:-1:2]) + power[-1])
    change = energy[-1] - energy[0]
    error = abs(float(work - change)) / abs(float(change))
    assert error < POWER_TOL, (
        f"∫τ·q̇ dt = {work:.9f} J against Δ(T+V) = {change:.9f} J: relative {error:.2e}"
    )


def test_holding_torques_do_the_virtual_work_of_gravity(model, states):
    """At rest, τ·δq = δV for every virtual displacement δX (central differences, not autodiff)."""
    poses = states[0]
    zeros = jnp.zeros_like(poses)
    tau = batched_inverse(model, poses, zeros, zeros)
    step = 1e-6 * jnp.asarray(np.random.default_rng(7).normal(size=poses.shape))

    def virtual_work(pose, delta, torque):
        ik = lambda x: inverse_kinematics(model.geometry, x)
        joint_work = torque @ (ik(pose + delta) - ik(pose - delta))
        return joint_work, D.potential_energy(model, pose + delta) - D.potential_energy(
            model, pose - delta
        )

    joint_work, potential_change = jax.vmap(virtual_work)(poses, step, tau)
    error = np.max(np.abs(joint_work - potential_change)) / np.max(np.abs(potential_change))
    assert error < VIRTUAL_WORK_TOL, f"τ·δq against δV at static poses, relative: {error:.2e}"


def test_joint_space_form_matches_task_space(model, states):
    poses, vel, acc = states
    tau = batched_inverse(model, poses, vel, acc)

    def residual(pose, pose_dot, pose_ddot, torque):
        terms = joint_space(model, pose, pose_dot)
        _, _, q_ddot = joint_motion(model.geometry, pose, pose_dot, pose_ddot)
        lhs = terms.mass_matrix @ q_ddot + terms.coriolis_forces + terms.gravity_forces
        return lhs - torque, terms.mass_matrix

    error, mass = jax.jit(jax.vmap(residual))(poses, vel, acc, tau)
    relative = np.max(np.abs(error)) / np.max(np.abs(tau))
    assert relative < JOINT_SPACE_TOL, f"M q̈ + C q̇ + G − τ, relative: {relative:.2e}"
    assert np.min(np.linalg.eigvalsh(mass)) > 0, "joint-space mass matrix positive definite"


def test_free_motion_conserves_energy(model):
    weightless = model.replace(gravity=jnp.asarray(0.0))
    start = integrate.State(
        pose=jnp.asarray([0.005, -0.01, 0.0, 0.01, 0.02, -0.01]),
        pose_dot=jnp.asarray([0.04, -0.03, 0.02, 0.15, -0.12, 0.2]),
    )
    dt, steps = 1e-3, 1000
    no_torque = lambda t, state: jnp.zeros(6)
    trajectory = jax.jit(lambda s: integrate.rollout(weightless, s, no_torque, dt, steps))(start)
    assert trajectory.pose.shape == (steps + 1, 6), "rollout length: initial state plus N"
    energy = jax.vmap(lambda x, v: D.kinetic_energy(weightless, x, v))(*trajectory)
    drift = float(jnp.max(jnp.abs(energy - energy[0])) / energy[0])
    margin = jax.vmap(lambda p: ik_margin(model.geometry, p))(trajectory.pose)
    assert np.min(margin) > MIN_MARGIN, "IK margin along the free motion"
    assert drift < ENERGY_DRIFT_TOL, f"relative energy drift over 1 s: {drift:.2e}"
    print(f"free motion, RK4 at 1 ms over 1 s: relative energy drift {drift:.2e}")


def test_rk4_step_is_fourth_order():
    """Global error at t = 1 s on ẏ = A y (a rotation) falls as dt⁴."""
    rate = jnp.array([[0.0, 1.0], [-1.0, 0.0]])
    field = lambda t, y: rate @ y
    y0 = jnp.array([1.0, 0.0])
    exact = lambda t: jnp.array([jnp.cos(t), -jnp.sin(t)])

    def global_error(dt, unroll):
        steps = int(round(1.0 / dt))
        step = lambda k, y: integrate.rk4_step(field, k * dt, y, dt, unroll)
        return float(jnp.max(jnp.abs(jax.lax.fori_loop(0, steps, step, y0) - exact(1.0))))

    for unroll in (True, False):
        errors = np.array([global_error(dt, unroll) for dt in (0.1, 0.05, 0.025)])
        order = np.log2(errors[:-1] / errors[1:])
        assert np.all(order > RK4_ORDER_MIN), f"RK4 (unroll={unroll}) observed order {order}"
