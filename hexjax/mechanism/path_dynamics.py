"""Crank motion and torques of many sampled poses at once, in closed form (SPEC §2, §3, §5).

The planner evaluates ~10⁴ candidate trajectories of 1000 samples each; per sample it needs
the crank angles, speeds, accelerations and torques and every pose margin. The leg terms
(`kinematics.legs`), the rods' momenta and end masses (`dynamics.rod_momenta`,
`dynamics.end_masses`), the plate's angular velocity (`rotations.angular_velocity`), the
rods' Plücker lines (`singularity.plucker_lines`) and the pose margins
(`workspace.pose_margins`) are written once, component-first, for arrays whose **sample
axis comes last** — a pose batch is (6, N), leg vectors are (3, 6, N): component, leg,
sample — so that every operation is elementwise over the samples, which XLA fuses into
loops over them (vmapped, the per-pose layout runs as hundreds of small kernels on
(N, 6, 3) arrays whose 3-vectors sit across the fast axis).

`crank_motion` is the one term kept twice, on purpose: it is the closed form of what
`kinematics.joint_motion` and `dynamics.inverse_dynamics` compute by autodiff (forward-mode
products through the IK, and the Kane form of `dynamics.task_space`), which are its
reference (`tests/test_sampled.py`) and several times slower. For leg i with shaft centre
`A_i`, crank tip `D_i`, platform joint `B_i = o + r_i` (`r_i = R b_i`) and rod vector
`u_i = B_i − D_i`:

- loop closure `|u_i|² = s²` differentiated once and twice in time:
  `λ̇_i = u_i·Ḃ_i / u_i·D_i'` and `λ̈_i = (|u̇_i|² + u_i·B̈_i − λ̇_i² u_i·D_i'') / u_i·D_i'`,
  with `Ḃ_i = ṗ + ω × r_i`, `B̈_i = p̈ + ω̇ × r_i + ω × (ω × r_i)` (ω, ω̇ in the base frame);
- torques by virtual power: each body's required force `f = P a + w` (momentum rate plus
  weight); the cranks and the rods' crank-tip ends load their own servo directly,
  `c_i = (I_c + I_rotor) λ̈_i + f_Di·D_i'`; the plate and the rods' plate ends sum to a
  wrench `W` (force, and moment about the platform origin), which the rods carry as axial
  forces `y` with `Âᵀ y = [W_f, W_m / L]`, `Â` the Plücker matrix of the type II measure
  (any length L); then `τ_i = c_i + (û_i·D_i') y_i + F(λ̇_i)`, F the servo friction.
"""

from typing import NamedTuple

import jax
import jax.numpy as jnp
from jaxtyping import ArrayLike, Float

from hexjax.mechanism.dynamics import Model, end_masses, friction_torque, rod_momenta
from hexjax.mechanism.kinematics import legs, pad_axes
from hexjax.mechanism.linalg import solve
from hexjax.mechanism.rotations import angular_velocity, cross, dot, matvec
from hexjax.mechanism.singularity import plucker_lines

__all__ = ["CrankMotion", "crank_motion"]


class CrankMotion(NamedTuple):
    """Crank motion and torques at N samples, each (6, N): crank i, sample k; SI.

    Attributes:
      q: crank angles λ, rad.
      q_dot: speeds, rad/s.
      q_ddot: accelerations, rad/s².
      tau: actuator torques, N·m (as `dynamics.inverse_dynamics`).
    """

    q: jax.Array
    q_dot: jax.Array
    q_ddot: jax.Array
    tau: jax.Array


def crank_motion(
    model: Model,
    pose: Float[ArrayLike, "6 ..."],
    pose_dot: Float[ArrayLike, "6 ..."],
    pose_ddot: Float[ArrayLike, "6 ..."],
) -> CrankMotion:
    """Crank angles, speeds, accelerations and torques along sampled poses.

    The same values as `kinematics.joint_motion` and `dynamics.inverse_dynamics` at each
    sample (see the module docstring for the equations); the sample axes are last. A second
    algorithm beside those autodiff forms on purpose: they are its reference, and it is the
    planner's fast path (`benchmarks/bench_evaluation.py`).

    Args:
      model: dynamic model.
      pose, pose_dot, pose_ddot: (6, N) poses ([x, y, z] m, [γ, β, α] rad) and their first
        two time derivatives (or (6, ...), any sample axes; (6,) for one pose).

    Returns:
      The `CrankMotion`, each field (6, N) (the pose's shape).
    """
    geom = model.geometry
    leg = legs(geom, pose)
    a = geom.crank_length
    sample_ndim = pose.ndim - 1
    up = pad_axes(jnp.array([0.0, 0.0, 1.0], pose.dtype)[:, None], sample_ndim) * model.gravity
    # Plate: angular velocity and acceleration (base frame), point velocities, accelerations.
    omega, omega_dot = jax.jvp(
        angular_velocity, (pose[3:], pose_dot[3:]), (pose_dot[3:], pose_ddot[3:])
    )
    omega, omega_dot = omega[:, None], omega_dot[:, None]  # (3, 1, N)
    velocity, acceleration = pose_dot[:3, None], pose_ddot[:3, None]

    def point_motion(offset):
        spin = cross(omega, offset)
        return velocity + spin, acceleration + cross(omega_dot, offset) + cross(omega, spin)

    joint_velocity, joint_acceleration = point_motion(leg.arms)
    # Cranks, from the loop closure |u|² = s² (D' = a n̂, D'' = −a ê).
    rods, tip_rate = leg.rods, a * leg.crank_normal
    lever = dot(rods, tip_rate)  # u·D'
    q_dot = dot(rods, joint_velocity) / lever
    rod_rate = joint_velocity - tip_rate * q_dot[None]
    q_ddot = (
        dot(rod_rate, rod_rate)
        + dot(rods, joint_acceleration)
        + q_dot**2 * a * dot(rods, leg.crank_arm)
    ) / lever
    tip_acceleration = tip_rate * q_ddot[None] - a * leg.crank_arm * (q_dot**2)[None]
    # Required forces f = P a + w of every body.
    tip_mass, joint_mass = end_masses(model)
    tip_force, joint_force = rod_momenta(model, tip_acceleration, joint_acceleration)
    tip_force, joint_force = tip_force + tip_mass * up, joint_force + joint_mass * up
    rotation = leg.rotation
    com = matvec(rotation, pad_axes(model.platform_com[:, None], sample_ndim))
    _, com_acceleration = point_motion(com)
    com_force = model.platform_mass * (com_acceleration + up)
    inertia = pad_axes(model.platform_inertia[:, :, None], sample_ndim)
    transpose = jnp.swapaxes(rotation, 0, 1)
    body_omega, body_omega_dot = matvec(transpose, omega), matvec(transpose, omega_dot)
    spin = cross(body_omega, matvec(inertia, body_omega))
    body_torque = matvec(inertia, body_omega_dot) + spin
    # The plate's wrench about its origin, carried by the rods' axial forces.
    force = com_force[:, 0] + jnp.sum(joint_force, axis=1)
    moment = (
        cross(com, com_force)[:, 0]
        + matvec(rotation, body_torque)[:, 0]
        + jnp.sum(cross(leg.arms, joint_force), axis=1)
    )
    # Any length homogenises the solve to the same forces; the plate radius balances it.
    scale = geom.platform_radius
    axial = solve(plucker_lines(leg, scale), jnp.concatenate([force, moment / scale]))
    unit_lever = lever * jax.lax.rsqrt(dot(rods, rods))  # û·D'
    own = (model.crank_inertia + model.rotor_inertia) * q_ddot + dot(tip_force, tip_rate)
    tau = own + unit_lever * axial + friction_torque(model, q_dot)
    return CrankMotion(leg.crank_angles, q_dot, q_ddot, tau)
