"""Rigid-body dynamics of the 6-RSS platform in task space (SPEC §3, thesis Eq. 2-47, 4-1).

The Lagrangian `L = T(X, Ẋ) − V(X)` is written in the platform pose `X` (SPEC §1); every body's
motion follows from `X` through the closed-form inverse kinematics, and every term of the
equations of motion is an exact derivative by automatic differentiation — no finite
differences and no hand-derived Jacobians. The task-space equation is

    M_t(X) Ẍ + h(X, Ẋ) = Jᵀ (τ − F(q̇) + τ_d),

with `M_t = ∂²T/∂Ẋ²`, `h = (∂²T/∂Ẋ∂X) Ẋ − ∂T/∂X + ∂V/∂X` (Euler–Lagrange), `J = ∂q/∂X` and
`τ·q̇ = (Jᵀτ)·Ẋ` (virtual power). `task_space` evaluates every term at once in the equivalent
virtual-power (Kane) form — body velocities and accelerations pushed forward through the IK,
momentum rates and weights pulled back by the body-velocity Jacobian — several times cheaper
than differentiating T twice; `tests/test_dynamics.py` checks the terms against the literal
Euler–Lagrange derivatives of `kinetic_energy` and `potential_energy`. Bodies:

- plate: mass, inertia about its COM in body axes, COM offset; its angular velocity that of
  `Ṙ Rᵀ` (`rotations.angular_velocity`, base frame), taken to the platform frame by `Rᵀ`;
- crank i: inertia about its shaft plus the servo rotor reflected to the output, `½ I λ̇_i²`;
  its weight acts at its COM, `crank_com` along the arm;
- rod i: uniform thin rod from crank tip `D_i` to platform joint `B_i`,
  `T = m/6 (|v_D|² + v_D·v_B + |v_B|²)` (`rod_momenta`), its weight at its midpoint
  (`end_masses`: crank and rod weights lumped at the leg's joints);
- joint friction `F(q̇) = b q̇ + F_c tanh(q̇ / v_c)` at each servo (viscous + smooth Coulomb).

**Disturbance sign.** `tau_dist` is a torque at the cranks that adds to the actuator torque,
as the thesis simulates it ("disturbance torque added to the output of the controller",
Eq. 4-39, Case 1) and as SPEC §3 writes `+ Jᵀ τ_d`. The joint-space form of thesis Eq. 4-1,
`M q̈ + C q̇ + G = τ − F − τ_d`, names the same disturbance with the opposite sign:
its `τ_d` is `−tau_dist`.

Every function acts on one state; callers `jax.vmap`. The joint-space form of the same
terms, for the controllers, is `hexjax.mechanism.joint_space`.
"""

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp
from jaxtyping import Array, ArrayLike, Float

from hexjax.mechanism.geometry import Geometry, Scalar, base_joints
from hexjax.mechanism.kinematics import (
    crank_tips,
    inverse_kinematics,
    pad_to_rank,
    platform_joints,
    platform_position,
)
from hexjax.mechanism.linalg import spd_solve
from hexjax.mechanism.rotations import angular_velocity, euler_zyx_to_matrix
from hexjax.runtime.pytree import register_dataclass

__all__ = [
    "Model",
    "TaskSpaceDynamics",
    "bias_forces",
    "crank_torques",
    "end_masses",
    "forward_dynamics",
    "friction_torque",
    "gravity_forces",
    "inverse_dynamics",
    "kinetic_energy",
    "mass_matrix",
    "potential_energy",
    "rod_momenta",
    "task_space",
]


# A servo's parameter: one value for all six, or one a servo.
ServoValue = Float[ArrayLike, ""] | Float[ArrayLike, "6"]
# Fields of a batch of plants: the batch first (as `jax.vmap` takes it), or last as lanes
# (`hexjax.control.batched_loop`), about the field's own shape.
LaneScalar = Float[ArrayLike, "lanes"]
LaneServoValue = (
    Float[ArrayLike, "lanes"] | Float[ArrayLike, "6 lanes"] | Float[ArrayLike, "batch 6"]
)


@register_dataclass
@dataclasses.dataclass(frozen=True)
class Model:
    """Geometry and inertial parameters of the hexapod; every field a pytree leaf.

    Attributes:
      geometry: kinematic parameters.
      platform_mass: () m_p, plate (with payload), kg.
      platform_inertia: (3, 3) plate inertia about its COM, platform-frame axes, kg·m².
      platform_com: (3,) plate COM in the platform frame, m.
      crank_mass: () one crank arm, kg.
      crank_com: () distance of the crank COM from the shaft axis along the arm, m.
      crank_inertia: () one crank arm about its shaft, kg·m².
      rotor_inertia: () servo rotor inertia reflected to the output shaft, kg·m².
      rod_mass: () one rod, kg (uniform thin rod).
      gravity: () gravitational acceleration along −z of the base frame, m/s².
      viscous_friction: () b, servo viscous friction, N·m·s/rad; or (6,), one a servo.
      coulomb_friction: () F_c, servo Coulomb friction, N·m; or (6,), one a servo.
      coulomb_speed: () v_c, speed that smooths the Coulomb term, rad/s.

    A batch of plants holds each field (but the geometry) with the batch first, or last as
    lanes for the functions written states-last (`hexjax.control.batched_loop`: a (6,)
    friction as (6, B)).
    """

    geometry: Geometry
    platform_mass: Scalar | LaneScalar
    platform_inertia: (
        Float[ArrayLike, "3 3"] | Float[ArrayLike, "3 3 lanes"] | Float[ArrayLike, "batch 3 3"]
    )
    platform_com: Float[ArrayLike, "3"] | Float[ArrayLike, "3 lanes"] | Float[ArrayLike, "batch 3"]
    crank_mass: Scalar | LaneScalar
    crank_com: Scalar | LaneScalar
    crank_inertia: Scalar | LaneScalar
    rotor_inertia: Scalar | LaneScalar
    rod_mass: Scalar | LaneScalar
    gravity: Scalar | LaneScalar
    viscous_friction: ServoValue | LaneServoValue
    coulomb_friction: ServoValue | LaneServoValue
    coulomb_speed: Scalar | LaneScalar

    def replace(self, **changes) -> "Model":
        """A copy with some fields changed (e.g. a heavier plate for a mismatched plant)."""
        return dataclasses.replace(self, **changes)


class _BodyPoints(NamedTuple):
    """Configuration of every moving body at one pose (base frame, m and rad)."""

    crank_angles: jax.Array  # (6,) λ_i
    plate_rotation: jax.Array  # (3, 3) R
    plate_com: jax.Array  # (3,)
    crank_coms: jax.Array  # (6, 3)
    crank_tips: jax.Array  # (6, 3) D_i
    platform_joints: jax.Array  # (6, 3) B_i


# Jitted, as `kinematics.legs`: traced once for its every use under jvp and vmap below.
@jax.jit
def _body_points(model: Model, pose: ArrayLike) -> _BodyPoints:
    geom = model.geometry
    q = inverse_kinematics(geom, pose)
    tips = crank_tips(geom, q)
    shafts = base_joints(geom)
    rotation = euler_zyx_to_matrix(pose[3:])
    return _BodyPoints(
        crank_angles=q,
        plate_rotation=rotation,
        plate_com=platform_position(geom, pose) + rotation @ model.platform_com,
        crank_coms=shafts + (model.crank_com / geom.crank_length) * (tips - shafts),
        crank_tips=tips,
        platform_joints=platform_joints(geom, pose),
    )


class _BodyMotion(NamedTuple):
    """Velocities of the moving bodies (or their accelerations, or momenta: same structure).

    Each is linear in Ẋ, so that `T = ½ Σ v·p` over the fields, with p the momenta.
    """

    plate_com: jax.Array  # (3,) base frame
    plate_omega: jax.Array  # (3,) angular, platform frame
    crank_angles: jax.Array  # (6,)
    crank_tips: jax.Array  # (6, 3)
    platform_joints: jax.Array  # (6, 3)


def _body_velocities(model: Model, pose: ArrayLike, pose_dot: ArrayLike) -> _BodyMotion:
    """Body velocities by one forward-mode product through the IK; the plate's `ω` is
    `rotations.angular_velocity` (that of `Ṙ Rᵀ`) in the plate's frame, `Rᵀ ω`."""
    points, rates = jax.jvp(lambda x: _body_points(model, x), (pose,), (pose_dot,))
    omega = angular_velocity(pose[3:], pose_dot[3:])
    return _BodyMotion(
        plate_com=rates.plate_com,
        plate_omega=points.plate_rotation.T @ omega,
        crank_angles=rates.crank_angles,
        crank_tips=rates.crank_tips,
        platform_joints=rates.platform_joints,
    )


def rod_momenta(
    model: Model, tip: Float[ArrayLike, "..."], joint: Float[ArrayLike, "..."]
) -> tuple[Float[Array, "..."], Float[Array, "..."]]:
    """Momenta of the rods conjugate to their ends' velocities (or rates, given accelerations).

    `m/6 (2 v_D + v_B, v_D + 2 v_B)`, the uniform thin rod's kinetic form
    `T = m/6 (|v_D|² + v_D·v_B + |v_B|²)`, kg·m/s (N).

    Args:
      model: dynamic model (its rod mass).
      tip, joint: velocities v_D of the crank tips and v_B of the platform joints, m/s, of any
        one shape (e.g. (6, 3) rows, or (3, 6, ...) component-first).

    Returns:
      The momenta at the crank tips and at the platform joints, each of that shape.
    """
    rod = model.rod_mass / 6
    return rod * (2 * tip + joint), rod * (tip + 2 * joint)


def _momenta(model: Model, vel: _BodyMotion) -> _BodyMotion:
    """Momenta conjugate to the body velocities (or their rates, given accelerations)."""
    tips, joints = rod_momenta(model, vel.crank_tips, vel.platform_joints)
    return _BodyMotion(
        plate_com=model.platform_mass * vel.plate_com,
        plate_omega=model.platform_inertia @ vel.plate_omega,
        crank_angles=(model.crank_inertia + model.rotor_inertia) * vel.crank_angles,
        crank_tips=tips,
        platform_joints=joints,
    )


def kinetic_energy(
    model: Model, pose: Float[ArrayLike, "6"], pose_dot: Float[ArrayLike, "6"]
) -> Float[Array, ""]:
    """Kinetic energy of plate, cranks (with rotors) and rods (SPEC §3).

    `T = ½ m_p |ṗ_c|² + ½ ω_Pᵀ I_p ω_P + Σ_i ½ (I_c + I_rotor) λ̇_i² + Σ_i m_r/6 (|v_D|² + v_D·v_B
    + |v_B|²)`, with ω_P the plate's angular velocity in its own frame.

    Args:
      model: dynamic model.
      pose: (6,) [x, y, z] m, [γ, β, α] rad.
      pose_dot: (6,) its time derivative, m/s and rad/s.

    Returns:
      () T in J.
    """
    vel = _body_velocities(model, pose, pose_dot)
    return 0.5 * sum(jnp.vdot(v, p) for v, p in zip(vel, _momenta(model, vel), strict=True))


def potential_energy(model: Model, pose: Float[ArrayLike, "6"]) -> Float[Array, ""]:
    """() gravitational potential energy V, J, zero with every body at base height.

    Args:
      model: dynamic model.
      pose: (6,) pose, SI.
    """
    points = _body_points(model, pose)
    heights = (
        model.platform_mass * points.plate_com[2]
        + model.crank_mass * jnp.sum(points.crank_coms[:, 2])
        + 0.5 * model.rod_mass * jnp.sum(points.crank_tips[:, 2] + points.platform_joints[:, 2])
    )
    return model.gravity * heights


def _rows(motion: _BodyMotion) -> jax.Array:
    """(n, k) every component of a `_BodyMotion` whose leaves end in an axis of size k."""
    return jnp.concatenate([leaf.reshape(-1, leaf.shape[-1]) for leaf in motion])


def _flat(motion: _BodyMotion) -> jax.Array:
    """(n,) every component of a `_BodyMotion` of vectors, in the row order of `_rows`."""
    return jnp.concatenate([leaf.ravel() for leaf in motion])


def end_masses(model: Model) -> tuple[Float[Array, "..."], Float[Array, "..."]]:
    """() masses, kg ((...) of a batch of plants), whose weights at each crank tip and each
    platform joint are the legs'.

    Crank i's COM moves as `crank_com / crank_length` of its tip, so its weight acts at the
    tip as that fraction of the crank's mass; each rod's weight is shared equally by its two
    ends. (`potential_energy` writes the same weights as heights; `_weights` are its rates.)
    """
    rod_end = 0.5 * model.rod_mass
    return model.crank_mass * model.crank_com / model.geometry.crank_length + rod_end, rod_end


def _weights(model: Model) -> _BodyMotion:
    """Weights of the bodies as forces conjugate to their velocities (N; rates of `V`)."""
    up = jnp.array([0.0, 0.0, 1.0]) * model.gravity
    tip_mass, joint_mass = end_masses(model)
    return _BodyMotion(
        plate_com=model.platform_mass * up,
        plate_omega=jnp.zeros(3),
        crank_angles=jnp.zeros(6),
        crank_tips=jnp.broadcast_to(tip_mass * up, (6, 3)),
        platform_joints=jnp.broadcast_to(joint_mass * up, (6, 3)),
    )


class TaskSpaceDynamics(NamedTuple):
    """Terms of `M_t Ẍ + h_v + g = Jᵀ (τ − F(q̇) + τ_d)` at one state, SI.

    Attributes:
      jacobian: (6, 6) `J = ∂q/∂X`, rad per m / rad per rad.
      mass_matrix: (6, 6) `M_t = ∂²T/∂Ẋ²`, kg and kg·m (SPD).
      velocity_forces: (6,) `h_v = (∂²T/∂Ẋ∂X) Ẋ − ∂T/∂X`, the Coriolis and centrifugal part of
        `h`; N on [x, y, z], N·m on [γ, β, α].
      gravity_forces: (6,) `g = ∂V/∂X`, same units.
      crank_speeds: (6,) `q̇ = J Ẋ`, rad/s.
      crank_drift: (6,) `J̇ Ẋ`, the crank accelerations of the motion with `Ẍ = 0`, rad/s².
    """

    jacobian: jax.Array
    mass_matrix: jax.Array
    velocity_forces: jax.Array
    gravity_forces: jax.Array
    crank_speeds: jax.Array
    crank_drift: jax.Array


def task_space(
    model: Model, pose: Float[ArrayLike, "6"], pose_dot: Float[ArrayLike, "6"]
) -> TaskSpaceDynamics:
    """Every term of the task-space equation of motion at a state, in one pass.

    All terms come from the body-velocity Jacobian `V(X)` (velocities `v = V Ẋ` of every body,
    six forward-mode columns through the IK) and the drift accelerations `a₀ = V̇ Ẋ` (one
    second-order forward-mode product), in the virtual-power (Kane) form: with momenta
    `p = P v` and body weights `w`,

        J = rows of V for the crank angles,   M_t = Vᵀ P V,
        h_v = Vᵀ (P a₀ + ω × I_p ω),          g = Vᵀ w.

    The Kane form equals the Euler–Lagrange derivatives because `T = ½ Σ v_k·p_k` with every
    `v_k` linear in Ẋ; `tests/test_dynamics.py` checks each term against differentiating
    `kinetic_energy` and `potential_energy` directly, which costs several times more.

    Args:
      model: dynamic model.
      pose, pose_dot: (6,) pose and velocity, SI.

    Returns:
      the `TaskSpaceDynamics` at `(pose, pose_dot)`.
    """
    velocity_of = lambda x, x_dot: _body_velocities(model, x, x_dot)
    velocity_jacobian = jax.jacfwd(velocity_of, argnums=1)(pose, jnp.zeros_like(pose))
    vel, drift = jax.jvp(lambda x: velocity_of(x, pose_dot), (pose,), (pose_dot,))
    momentum_jacobian = jax.vmap(lambda v: _momenta(model, v), in_axes=-1, out_axes=-1)(
        velocity_jacobian
    )
    rates = _momenta(model, drift)
    gyroscopic = jnp.cross(vel.plate_omega, model.platform_inertia @ vel.plate_omega)
    rates = rates._replace(plate_omega=rates.plate_omega + gyroscopic)
    # One product Vᵀ [P V | P a₀ + gyroscopic | w] for the three pulled-back terms.
    columns = [_rows(momentum_jacobian), _flat(rates)[:, None], _flat(_weights(model))[:, None]]
    pulled = _rows(velocity_jacobian).T @ jnp.concatenate(columns, axis=1)
    return TaskSpaceDynamics(
        jacobian=velocity_jacobian.crank_angles,
        mass_matrix=pulled[:, :6],
        velocity_forces=pulled[:, 6],
        gravity_forces=pulled[:, 7],
        crank_speeds=vel.crank_angles,
        crank_drift=drift.crank_angles,
    )


def mass_matrix(model: Model, pose: Float[ArrayLike, "6"]) -> Float[Array, "6 6"]:
    """(6, 6) task-space mass matrix `M_t = ∂²T/∂Ẋ²` (SI), symmetric positive definite.

    Args:
      model: dynamic model.
      pose: (6,) pose, SI.
    """
    return task_space(model, pose, jnp.zeros_like(pose)).mass_matrix


def gravity_forces(model: Model, pose: Float[ArrayLike, "6"]) -> Float[Array, "6"]:
    """(6,) gravity term of `h`, `∂V/∂X`: N on [x, y, z], N·m on [γ, β, α]."""
    return task_space(model, pose, jnp.zeros_like(pose)).gravity_forces


def bias_forces(
    model: Model, pose: Float[ArrayLike, "6"], pose_dot: Float[ArrayLike, "6"]
) -> Float[Array, "6"]:
    """(6,) `h(X, Ẋ)`: Coriolis, centrifugal and gravity terms of the task-space equation.

    `h = (∂²T/∂Ẋ∂X) Ẋ − ∂T/∂X + ∂V/∂X`; N on [x, y, z], N·m on [γ, β, α].

    Args:
      model: dynamic model.
      pose, pose_dot: (6,) pose and velocity, SI.
    """
    terms = task_space(model, pose, pose_dot)
    return terms.velocity_forces + terms.gravity_forces


def friction_torque(model: Model, q_dot: Float[ArrayLike, "6 ..."]) -> Float[Array, "6 ..."]:
    """(6, ...) servo friction `F(q̇) = b q̇ + F_c tanh(q̇ / v_c)`, N·m, for crank speeds
    (6, ...) rad/s; a per-servo (6,) b or F_c is servo i's at row i, whatever the trailing
    axes."""
    q_dot = jnp.asarray(q_dot)
    per_servo = lambda value: pad_to_rank(value, q_dot.ndim)
    coulomb = per_servo(model.coulomb_friction) * jnp.tanh(q_dot / model.coulomb_speed)
    return per_servo(model.viscous_friction) * q_dot + coulomb


def inverse_dynamics(
    model: Model,
    pose: Float[ArrayLike, "6"],
    pose_dot: Float[ArrayLike, "6"],
    pose_ddot: Float[ArrayLike, "6"],
) -> Float[Array, "6"]:
    """Crank torques that produce a task-space motion: `τ = J⁻ᵀ (M_t Ẍ + h) + F(q̇)`.

    Args:
      model: dynamic model.
      pose, pose_dot, pose_ddot: (6,) pose and its first two time derivatives, SI.

    Returns:
      (6,) τ, N·m, one per crank.
    """
    return crank_torques(model, task_space(model, pose, pose_dot), pose_ddot)


def crank_torques(
    model: Model, terms: TaskSpaceDynamics, pose_ddot: Float[ArrayLike, "6"]
) -> Float[Array, "6"]:
    """(6,) `τ = J⁻ᵀ (M_t Ẍ + h) + F(q̇)`, N·m, from the `task_space` terms at a state.

    For callers that need the terms themselves too (crank motion, as `trajectory` does).

    Args:
      model: dynamic model (its friction).
      terms: `task_space(model, pose, pose_dot)`.
      pose_ddot: (6,) Ẍ, SI.
    """
    wrench = terms.mass_matrix @ pose_ddot + terms.velocity_forces + terms.gravity_forces
    return jnp.linalg.solve(terms.jacobian.T, wrench) + friction_torque(model, terms.crank_speeds)


def forward_dynamics(
    model: Model,
    pose: Float[ArrayLike, "6"],
    pose_dot: Float[ArrayLike, "6"],
    tau: Float[ArrayLike, "6"],
    tau_dist: Float[ArrayLike, "6"] | None = None,
) -> Float[Array, "6"]:
    """Task-space acceleration under crank torques: `Ẍ = M_t⁻¹ (Jᵀ(τ − F(q̇) + τ_d) − h)`.

    Args:
      model: dynamic model.
      pose, pose_dot: (6,) pose and velocity, SI.
      tau: (6,) actuator torques, N·m.
      tau_dist: (6,) disturbance torques at the cranks, N·m, added to `tau` (the module
        docstring gives the sign convention); none if None.

    Returns:
      (6,) Ẍ, m/s² on [x, y, z], rad/s² on [γ, β, α].
    """
    terms = task_space(model, pose, pose_dot)
    crank_torque = tau - friction_torque(model, terms.crank_speeds)
    if tau_dist is not None:
        crank_torque = crank_torque + tau_dist
    wrench = terms.jacobian.T @ crank_torque - terms.velocity_forces - terms.gravity_forces
    return spd_solve(terms.mass_matrix, wrench)
