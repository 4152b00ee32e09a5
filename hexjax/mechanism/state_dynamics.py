"""The task-space equation of motion in closed form, for many states at once (SPEC §3, §7).

The closed loop's plant needs `Ẍ = M_t⁻¹ (Jᵀ(τ − F(q̇) + τ_d) − h)` four times a control
step (RK4). `hexjax.mechanism.dynamics.task_space` gets its terms by autodiff through the IK —
six forward-mode columns and a second-order product, then one matrix product `Vᵀ [P V | …]`
— which batched becomes batched small matrix products, concatenations and transposes, each
a kernel of its own on a GPU. `terms` computes the same terms written out, **component-first
with the state axes last** (as `hexjax.mechanism.path_dynamics`, whose leg terms it shares):
a state batch is (6, ...), the body-velocity Jacobian is (direction, component, leg, ...),
and every operation is elementwise over the states or a sum over a few leading axes. The
model's fields may carry the states' axes too (a batch of plants, one a state), or none.

For leg i with shaft centre `A_i`, crank tip `D_i`, platform joint `B_i = o + r_i`
(`r_i = R b_i`), rod `u_i = B_i − D_i` and tip rate `D_i' = a n̂_i`, and a pose rate
direction d (a unit Ẋ: a translation, or one Euler angle's rate, whose angular velocity is
the column `E_d` of `rotations.angular_velocity`):

- velocities (the body-velocity Jacobian V): `v_B = ṗ + ω × r_i`, `λ̇_i = u_i·v_B / u_i·D_i'`
  (the loop closure, so `J = ∂q/∂X` is its rows), `v_D = D_i' λ̇_i`, the plate COM's
  `ṗ + ω × R c`, and the plate's angular velocity in its frame `Rᵀ ω`;
- drift accelerations a₀ (Ẍ = 0) as `path_dynamics.crank_motion` has them, and the forces
  they need, `f = P a₀ + w` (momentum rates with the plate's gyroscopic `ω × I ω`, weights);
- `M_t = Vᵀ P V`, `h = Vᵀ f` (velocity and gravity parts together), the Kane form of
  `dynamics.task_space`, which is this module's reference (`tests/test_state_dynamics.py`).
"""

from typing import NamedTuple

import jax
import jax.numpy as jnp
from jaxtyping import Array, ArrayLike, Float

from hexjax.mechanism.dynamics import Model, end_masses, friction_torque, rod_momenta
from hexjax.mechanism.kinematics import Legs, legs, pad_axes, pad_to_rank
from hexjax.mechanism.linalg import spd_solve
from hexjax.mechanism.rotations import angular_velocity, cross, dot, matvec

__all__ = ["StateTerms", "pose_acceleration", "terms"]


class StateTerms(NamedTuple):
    """Terms of `M_t Ẍ + h = Jᵀ (τ − F(q̇) + τ_d)` at states (6, ...), SI.

    Attributes:
      jacobian: (6, 6, ...) `J[i, d] = ∂q_i/∂X_d`, rad per m / rad per rad.
      mass_matrix: (6, 6, ...) `M_t` (symmetric positive definite), kg and kg·m.
      bias_forces: (6, ...) `h`, Coriolis, centrifugal and gravity together; N on [x, y, z],
        N·m on [γ, β, α].
      crank_angles: (6, ...) q = IK(X), rad.
      crank_speeds: (6, ...) `q̇ = J Ẋ`, rad/s.
    """

    jacobian: jax.Array
    mass_matrix: jax.Array
    bias_forces: jax.Array
    crank_angles: jax.Array
    crank_speeds: jax.Array


def _unit_rates(pose: ArrayLike) -> tuple[jax.Array, jax.Array]:
    """The plate origin's velocity and the plate's angular velocity (base frame), each
    (6, 3, ...), of the six unit pose rates (direction d first) at poses (6, ...)."""
    eye = jnp.eye(6, dtype=pose.dtype).reshape(6, 6, *(1,) * (pose.ndim - 1))
    rates = jnp.broadcast_to(eye, (6, *pose.shape))
    omega = jax.vmap(lambda rate: angular_velocity(pose[3:], rate[3:]))(rates)
    return rates[:, :3], omega


class _Bodies(NamedTuple):
    """A quantity of every moving body, conjugate pairs of which sum to power: velocities,
    accelerations, momenta or forces; the state axes last."""

    plate_com: jax.Array  # (3, ...) base frame
    plate_omega: jax.Array  # (3, ...) angular, platform frame
    cranks: jax.Array  # (6, ...) crank angles
    tips: jax.Array  # (3, 6, ...) crank tips D_i
    joints: jax.Array  # (3, 6, ...) platform joints B_i


def _power(a: _Bodies, b: _Bodies) -> jax.Array:
    """(...) Σ over bodies and components of a·b."""
    return (
        dot(a.plate_com, b.plate_com)
        + dot(a.plate_omega, b.plate_omega)
        + jnp.sum(a.cranks * b.cranks, axis=0)
        + jnp.sum(dot(a.tips, b.tips), axis=0)
        + jnp.sum(dot(a.joints, b.joints), axis=0)
    )


def _momenta(model: Model, inertia: jax.Array, v: _Bodies) -> _Bodies:
    """Momenta `P v` of body velocities (or the momentum rates of accelerations); inertia
    (3, 3, 1...) the plate's, padded to the state axes."""
    tips, joints = rod_momenta(model, v.tips, v.joints)
    return _Bodies(
        plate_com=model.platform_mass * v.plate_com,
        plate_omega=matvec(inertia, v.plate_omega),
        cranks=(model.crank_inertia + model.rotor_inertia) * v.cranks,
        tips=tips,
        joints=joints,
    )


def _body_velocities(
    leg: Legs, tip_rate: jax.Array, com: jax.Array, velocity: jax.Array, omega: jax.Array
) -> _Bodies:
    """The body velocities of a pose rate whose plate origin moves at `velocity` (3, ...) and
    turns at `omega` (3, ...), base frame; `tip_rate` (3, 6, ...) D', `com` (3, ...) R c."""
    joints = velocity[:, None] + cross(omega[:, None], leg.arms)
    cranks = dot(leg.rods, joints) / dot(leg.rods, tip_rate)
    return _Bodies(
        plate_com=velocity + cross(omega, com),
        plate_omega=matvec(jnp.swapaxes(leg.rotation[:, :, 0], 0, 1), omega),
        cranks=cranks,
        tips=tip_rate * cranks[None],
        joints=joints,
    )


def terms(
    model: Model, pose: Float[ArrayLike, "6 ..."], pose_dot: Float[ArrayLike, "6 ..."]
) -> StateTerms:
    """The `StateTerms` at states (6, ...), state axes last; (6,) for one state.

    The same values as `dynamics.task_space` (`jacobian`, `mass_matrix`, `velocity_forces +
    gravity_forces`, `crank_speeds`) at each state: the module docstring gives the equations.
    """
    geom = model.geometry
    sample_ndim = pose.ndim - 1
    leg = legs(geom, pose)
    a = geom.crank_length
    tip_rate = a * leg.crank_normal  # D' (3, 6, ...)
    rotation = leg.rotation[:, :, 0]  # R (3, 3, ...)
    com = matvec(rotation, pad_to_rank(model.platform_com, 1 + sample_ndim))  # R c (3, ...)
    inertia = pad_to_rank(model.platform_inertia, 2 + sample_ndim)
    velocity_of = lambda v, w: _body_velocities(leg, tip_rate, com, v, w)
    columns = jax.vmap(velocity_of)(*_unit_rates(pose))  # V: direction d first
    # The state's own velocities, and its drift accelerations (Ẍ = 0).
    omega, omega_dot = jax.jvp(
        angular_velocity, (pose[3:], pose_dot[3:]), (pose_dot[3:], jnp.zeros_like(pose_dot[3:]))
    )
    vel = velocity_of(pose_dot[:3], omega)
    spin = vel.joints - pose_dot[:3, None]  # ω × r
    joint_drift = cross(omega_dot[:, None], leg.arms) + cross(omega[:, None], spin)
    rod_rate = vel.joints - vel.tips
    crank_drift = (
        dot(rod_rate, rod_rate)
        + dot(leg.rods, joint_drift)
        + vel.cranks**2 * a * dot(leg.rods, leg.crank_arm)
    ) / dot(leg.rods, tip_rate)
    drift = _Bodies(
        plate_com=cross(omega_dot, com) + cross(omega, vel.plate_com - pose_dot[:3]),
        plate_omega=matvec(jnp.swapaxes(rotation, 0, 1), omega_dot),
        cranks=crank_drift,
        tips=tip_rate * crank_drift[None] - a * leg.crank_arm * (vel.cranks**2)[None],
        joints=joint_drift,
    )
    # The forces the drift needs: momentum rates (with the plate's ω × I ω) and weights.
    up = pad_axes(jnp.array([0.0, 0.0, 1.0], pose.dtype), sample_ndim) * model.gravity
    tip_mass, joint_mass = end_masses(model)
    forces = _momenta(model, inertia, drift)
    forces = forces._replace(
        plate_com=forces.plate_com + model.platform_mass * up,
        plate_omega=forces.plate_omega + cross(vel.plate_omega, matvec(inertia, vel.plate_omega)),
        tips=forces.tips + tip_mass * up[:, None],
        joints=forces.joints + joint_mass * up[:, None],
    )
    momenta = jax.vmap(lambda v: _momenta(model, inertia, v))(columns)
    mass = jax.vmap(lambda v: jax.vmap(lambda p: _power(v, p))(momenta))(columns)
    return StateTerms(
        jacobian=jnp.swapaxes(columns.cranks, 0, 1),
        mass_matrix=mass,
        bias_forces=jax.vmap(lambda v: _power(v, forces))(columns),
        crank_angles=leg.crank_angles,
        crank_speeds=vel.cranks,
    )


def pose_acceleration(
    model: Model,
    pose: Float[ArrayLike, "6 ..."],
    pose_dot: Float[ArrayLike, "6 ..."],
    tau: Float[ArrayLike, "6 ..."],
    tau_dist: Float[ArrayLike, "6 ..."] | None = None,
) -> Float[Array, "6 ..."]:
    """`Ẍ = M_t⁻¹ (Jᵀ(τ − F(q̇) + τ_d) − h)` (6, ...) at states (6, ...): `dynamics.forward_dynamics`
    with the state axes last.

    Args:
      model: dynamic model.
      pose, pose_dot: (6, ...) poses and velocities, SI.
      tau: (6, ...) actuator torques, N·m.
      tau_dist: (6, ...) disturbance torques at the cranks, N·m, added to `tau`; none if None.
    """
    state = terms(model, pose, pose_dot)
    crank_torque = tau - friction_torque(model, state.crank_speeds)
    if tau_dist is not None:
        crank_torque = crank_torque + tau_dist
    wrench = jnp.sum(state.jacobian * crank_torque[:, None], axis=0) - state.bias_forces
    return spd_solve(state.mass_matrix, wrench)
