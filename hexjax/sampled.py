"""Kinematics, dynamics and pose margins of many sampled poses at once (SPEC §2, §3, §5).

The planner evaluates ~10⁴ candidate trajectories of 1000 samples each; per sample it needs
the crank angles, speeds, accelerations and torques and every pose margin. The per-pose
functions of `kinematics`, `dynamics` and `workspace` are the reference; vmapped over samples
they run as hundreds of small kernels on (N, 6, 3) arrays, whose 3-vectors sit across the
fast axis. Here the same quantities are written for arrays whose **sample axis comes last**
— a pose batch is (6, N), leg vectors are (3, 6, N): component, leg, sample — so that every
operation is elementwise over the samples, which XLA fuses into loops over them: a
candidate's evaluation 2.2–2.8x faster on a 2-core CPU, objectives equal to 7e-16
(`benchmarks/bench_evaluation.py`; `tests/test_sampled.py` checks every output against the
reference).

The equations, for leg i with shaft centre `A_i`, crank direction `β_i`, crank tip `D_i`,
platform joint `B_i = o + r_i` (`r_i = R b_i`) and rod vector `u_i = B_i − D_i`:

- crank angle in closed form (`kinematics.inverse_kinematics`), `D_i' = ∂D_i/∂λ_i`;
- loop closure `|u_i|² = s²` differentiated once and twice in time:
  `λ̇_i = u_i·Ḃ_i / u_i·D_i'` and `λ̈_i = (|u̇_i|² + u_i·B̈_i − λ̇_i² u_i·D_i'') / u_i·D_i'`,
  with `Ḃ_i = ṗ + ω × r_i`, `B̈_i = p̈ + ω̇ × r_i + ω × (ω × r_i)` (ω, ω̇ in the base frame);
- torques by virtual power (the Kane form of `dynamics.task_space`): each body's required
  force `f = P a + w` (momentum rate plus weight); the cranks and the rods' crank-tip ends
  load their own servo directly, `c_i = (I_c + I_rotor) λ̈_i + f_Di·D_i'`; the plate and the
  rods' plate ends sum to a wrench `W` (force, and moment about the platform origin), which
  the rods carry as axial forces `y` with `Âᵀ y = [W_f, W_m / L]`, `Â` the Plücker matrix
  of the type II measure (rows `[û_i, (r_i × û_i)/L]`, any length L); then
  `τ_i = c_i + (û_i·D_i') y_i + F(λ̇_i)`, F the servo friction.

Transcendentals, each ~50 multiply-adds' time on XLA:CPU, are kept to one `atan2` a leg for
the crank angle (its `cos λ`, `sin λ` follow algebraically from the IK's terms) and one a
sample for each joint cone (the angle of the most deflected leg only).
"""

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hexjax.dynamics import Model, friction_torque
from hexjax.geometry import (
    Geometry,
    base_joints,
    crank_axes,
    crank_directions,
    platform_joints_local,
)
from hexjax.kinematics import angle_between
from hexjax.linalg import inverse_condition, solve
from hexjax.rotations import euler_zyx_to_matrix
from hexjax.workspace import PoseLimits, PoseMargins

__all__ = ["CrankMotion", "crank_motion", "pose_margins"]


def _dot(u: jax.Array, v: jax.Array) -> jax.Array:
    """Dot products of vectors (3, ...) along the first axis."""
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


def _cross(u: jax.Array, v: jax.Array) -> jax.Array:
    """Cross products (3, ...) of vectors (3, ...) along the first axis."""
    return jnp.stack(
        [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
    )


def _matvec(m: jax.Array, v: jax.Array) -> jax.Array:
    """Products (3, ...) of matrices (3, 3, ...) and vectors (3, ...) along the first axes."""
    return m[:, 0] * v[0][None] + m[:, 1] * v[1][None] + m[:, 2] * v[2][None]


def _angular_velocity(angles: jax.Array, rates: jax.Array) -> jax.Array:
    """(3, N) base-frame ω of ZYX angles (3, N) changing at rates (3, N):
    `ω = α̇ ẑ + β̇ Rz ŷ + γ̇ Rz Ry x̂` (`rotations.angular_velocity`)."""
    _, pitch, yaw = angles
    roll_rate, pitch_rate, yaw_rate = rates
    cb, sb, ca, sa = jnp.cos(pitch), jnp.sin(pitch), jnp.cos(yaw), jnp.sin(yaw)
    return jnp.stack(
        [
            ca * cb * roll_rate - sa * pitch_rate,
            sa * cb * roll_rate + ca * pitch_rate,
            yaw_rate - sb * roll_rate,
        ]
    )


def _legwise(points: jax.Array) -> jax.Array:
    """(3, 6, 1) components of per-leg vectors (6, 3), for broadcasting against (3, 6, N)."""
    return points.T[:, :, None]


class _Legs(NamedTuple):
    """Configuration of every leg at N poses; (3, 6, N) vectors in the base frame, m.

    Attributes:
      rotation: (3, 3, 1, N) plate rotation R.
      arms: `r_i = R b_i`, platform joint from the platform origin.
      rods: `u_i = B_i − D_i`, crank tip to platform joint.
      crank_angles: (6, N) λ_i, rad, in (−π, π].
      reach_ratio: (6, N) `Δ_i/ρ_i` of the IK (|·| ≤ 1 where the leg reaches).
      crank_arm: unit `(D_i − A_i)/a`.
      crank_normal: unit `D_i'/a`, the tip's direction of motion for a growing λ_i.
    """

    rotation: jax.Array
    arms: jax.Array
    rods: jax.Array
    crank_angles: jax.Array
    reach_ratio: jax.Array
    crank_arm: jax.Array
    crank_normal: jax.Array


def _legs(geom: Geometry, pose: jax.Array) -> _Legs:
    """The `_Legs` at poses (6, N): closed-form IK (thesis Eq. 2-24…2-27), branch `geom.branch`."""
    shafts = _legwise(base_joints(geom))
    beta = crank_directions(geom)[:, None]
    cos_beta, sin_beta = jnp.cos(beta), jnp.sin(beta)
    rotation = euler_zyx_to_matrix(pose[3:])[:, :, None]  # (3, 3, 1, N)
    arms = _matvec(rotation, _legwise(platform_joints_local(geom)))
    origin = jnp.stack([pose[0], pose[1], pose[2] + geom.home_height])[:, None]
    leg = origin + arms - shafts
    a = geom.crank_length
    delta = _dot(leg, leg) + a**2 - geom.rod_length**2
    m = 2 * a * leg[2]
    n = 2 * a * (leg[0] * cos_beta + leg[1] * sin_beta)
    inv_rho = jax.lax.rsqrt(m**2 + n**2)
    ratio = delta * inv_rho
    # λ = ψ − φ with sin ψ = Δ/ρ (cos ψ of the branch's sign) and φ = atan2(n, m): its cosine
    # and sine by the difference formulas, then one atan2 (an XLA:CPU atan2 or asin costs ~50
    # multiply-adds).
    sin_psi = jnp.clip(ratio, -1.0, 1.0)
    cos_psi = geom.branch * jnp.sqrt(1.0 - sin_psi**2)
    cos_phi, sin_phi = m * inv_rho, n * inv_rho
    cos_q = cos_psi * cos_phi + sin_psi * sin_phi
    sin_q = sin_psi * cos_phi - cos_psi * sin_phi
    angle = jnp.arctan2(sin_q, cos_q)
    angle = jnp.where(angle <= -np.pi, angle + 2 * np.pi, angle)  # −π (a signed zero) is π
    crank_arm = jnp.stack([cos_q * cos_beta, cos_q * sin_beta, sin_q])
    crank_normal = jnp.stack([-sin_q * cos_beta, -sin_q * sin_beta, cos_q])
    rods = leg - a * crank_arm
    return _Legs(rotation, arms, rods, angle, ratio, crank_arm, crank_normal)


def _plucker(legs: _Legs, length: jax.Array) -> jax.Array:
    """(6, 6, N) `Âᵀ`: column i the homogenised Plücker line `[û_i, (r_i × û_i)/L]` of rod i."""
    unit = legs.rods * jax.lax.rsqrt(_dot(legs.rods, legs.rods))[None]
    return jnp.concatenate([unit, _cross(legs.arms, unit) / length])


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
    model: Model, pose: jax.Array, pose_dot: jax.Array, pose_ddot: jax.Array
) -> CrankMotion:
    """Crank angles, speeds, accelerations and torques along sampled poses.

    The same values as `kinematics.joint_motion` and `dynamics.inverse_dynamics` at each
    sample (see the module docstring for the equations); the sample axis is last.

    Args:
      model: dynamic model.
      pose, pose_dot, pose_ddot: (6, N) poses ([x, y, z] m, [γ, β, α] rad) and their first
        two time derivatives.

    Returns:
      The `CrankMotion`, each field (6, N).
    """
    geom = model.geometry
    legs = _legs(geom, pose)
    a = geom.crank_length
    up = jnp.array([0.0, 0.0, 1.0], pose.dtype)[:, None, None] * model.gravity
    # Plate: angular velocity and acceleration (base frame), point velocities, accelerations.
    omega, omega_dot = jax.jvp(
        _angular_velocity, (pose[3:], pose_dot[3:]), (pose_dot[3:], pose_ddot[3:])
    )
    omega, omega_dot = omega[:, None], omega_dot[:, None]  # (3, 1, N)
    velocity, acceleration = pose_dot[:3, None], pose_ddot[:3, None]

    def point_motion(offset):
        spin = _cross(omega, offset)
        return velocity + spin, acceleration + _cross(omega_dot, offset) + _cross(omega, spin)

    joint_velocity, joint_acceleration = point_motion(legs.arms)
    # Cranks, from the loop closure |u|² = s² (D' = a n̂, D'' = −a ê).
    rods, tip_rate = legs.rods, a * legs.crank_normal
    lever = _dot(rods, tip_rate)  # u·D'
    q_dot = _dot(rods, joint_velocity) / lever
    rod_rate = joint_velocity - tip_rate * q_dot[None]
    q_ddot = (
        _dot(rod_rate, rod_rate)
        + _dot(rods, joint_acceleration)
        + q_dot**2 * a * _dot(rods, legs.crank_arm)
    ) / lever
    tip_acceleration = tip_rate * q_ddot[None] - a * legs.crank_arm * (q_dot**2)[None]
    # Required forces f = P a + w of every body (`dynamics._momenta`, `dynamics._weights`).
    rod = model.rod_mass / 6
    tip_mass = model.crank_mass * model.crank_com / a + 0.5 * model.rod_mass
    tip_force = rod * (2 * tip_acceleration + joint_acceleration) + tip_mass * up
    joint_force = rod * (tip_acceleration + 2 * joint_acceleration) + 0.5 * model.rod_mass * up
    rotation = legs.rotation
    com = _matvec(rotation, model.platform_com[:, None, None])
    _, com_acceleration = point_motion(com)
    com_force = model.platform_mass * (com_acceleration + up)
    inertia = model.platform_inertia[:, :, None, None]
    transpose = jnp.swapaxes(rotation, 0, 1)
    body_omega, body_omega_dot = _matvec(transpose, omega), _matvec(transpose, omega_dot)
    spin = _cross(body_omega, _matvec(inertia, body_omega))
    body_torque = _matvec(inertia, body_omega_dot) + spin
    # The plate's wrench about its origin, carried by the rods' axial forces.
    force = com_force[:, 0] + jnp.sum(joint_force, axis=1)
    moment = (
        _cross(com, com_force)[:, 0]
        + _matvec(rotation, body_torque)[:, 0]
        + jnp.sum(_cross(legs.arms, joint_force), axis=1)
    )
    # Any length homogenises the solve to the same forces; the plate radius balances it.
    scale = geom.platform_radius
    axial = solve(_plucker(legs, scale), jnp.concatenate([force, moment / scale]))
    unit_lever = lever * jax.lax.rsqrt(_dot(rods, rods))  # û·D'
    own = (model.crank_inertia + model.rotor_inertia) * q_ddot + _dot(tip_force, tip_rate)
    tau = own + unit_lever * axial + friction_torque(model, q_dot)
    return CrankMotion(legs.crank_angles, q_dot, q_ddot, tau)


def _rod_in_joint_frames(geom: Geometry, legs: _Legs) -> tuple[jax.Array, jax.Array]:
    """Unit rod directions (3, 6, N) in each crank's frame (arm, shaft axis, arm normal) and
    in the plate's frame (`kinematics.joint_cone_angles`)."""
    rod = legs.rods / geom.rod_length
    axes = _legwise(crank_axes(geom))
    in_crank = jnp.stack([_dot(rod, legs.crank_arm), _dot(rod, axes), _dot(rod, legs.crank_normal)])
    in_plate = _matvec(jnp.swapaxes(legs.rotation, 0, 1), rod)
    return in_crank, in_plate


def _largest_angle(u: jax.Array, v: jax.Array) -> jax.Array:
    """(N,) largest angle, rad, between vectors u and v (3, 6, N) over the 6 legs.

    The angle of the pair with the least cosine only: one atan2 a sample, not six.
    """
    cosine = _dot(u, v) * jax.lax.rsqrt(_dot(u, u) * _dot(v, v))
    widest = jnp.arange(u.shape[1])[:, None] == jnp.argmin(cosine, axis=0)[None]  # one-hot
    u, v = (jnp.sum(jnp.where(widest[None], x, 0.0), axis=1) for x in (u, v))
    return angle_between(u, v, axis=0)


def pose_margins(geom: Geometry, limits: PoseLimits, pose: jax.Array) -> PoseMargins:
    """The `workspace.PoseMargins` of poses (6, N), each field (N,).

    Reach, servo angle, spherical-joint cones (housings along the home rods) and the type II
    measure minus its threshold, as `workspace.pose_margins` at each pose.
    """
    legs = _legs(geom, pose)
    home = _legs(geom, jnp.zeros((6, 1), pose.dtype))
    cones = [
        limit - _largest_angle(now, then)
        for limit, now, then in zip(
            limits.cone_limit,
            _rod_in_joint_frames(geom, legs),
            _rod_in_joint_frames(geom, home),
            strict=True,
        )
    ]
    return PoseMargins(
        reach=1.0 - jnp.max(jnp.abs(legs.reach_ratio), axis=0),
        servo_angle=limits.angle_limit - jnp.max(jnp.abs(legs.crank_angles), axis=0),
        joint_cone=jnp.minimum(*cones),
        type2=inverse_condition(_plucker(legs, limits.characteristic_length))
        - limits.type2_threshold,
    )
