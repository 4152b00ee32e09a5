"""Kinematics of the 6-RSS platform (SPEC §2, thesis Eq. 2-13…2-37).

A pose is `X = [x, y, z, γ, β, α]` (m, rad): the platform frame's offset from its home
position `[0, 0, h0]` and its ZYX Euler angles. Joint coordinates `q` (6,) are crank angles
λ_i, rad, 0 with the crank horizontal, positive turning the tip upwards.

The leg terms (`legs`: IK terms, crank angle, crank frame, rods) are written once,
**component-first**: a pose batch is (6, ...), leg vectors are (3, 6, ...) (component, leg,
then any sample axes, elementwise), so that batched they are loops over the samples, which
XLA fuses (`hexjax.mechanism.path_dynamics`). One pose (6,) is the case with no sample axis; the
per-pose functions below (`inverse_kinematics`, `platform_joints`, `joint_cone_angles`, …) are that
case, and `jax.vmap` batches them as before.
"""

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from hexjax.errors import UnreachablePoseError
from hexjax.mechanism.geometry import (
    Geometry,
    base_joints,
    crank_axes,
    crank_directions,
    platform_joints_local,
)
from hexjax.mechanism.rotations import dot, euler_zyx_to_matrix, matvec

__all__ = [
    "FKInfo",
    "Legs",
    "UnreachablePoseError",
    "angle_between",
    "base_joints",
    "check_reachable",
    "crank_tips",
    "forward_kinematics",
    "ik_margin",
    "inverse_kinematics",
    "jacobian",
    "jacobian_dot",
    "joint_cone_angles",
    "joint_motion",
    "legs",
    "platform_joints",
    "rod_in_joint_frames",
    "wrap_angle",
]


def wrap_angle(angle: Float[ArrayLike, "..."]) -> Float[Array, "..."]:
    """Angles wrapped to (−π, π], rad, any shape."""
    return jnp.arctan2(jnp.sin(angle), jnp.cos(angle))


def pad_axes(x: ArrayLike, count: int) -> ArrayLike:
    """x with `count` trailing axes of size 1, to broadcast against arrays with sample axes."""
    return x.reshape(x.shape + (1,) * count)


def pad_to_rank(x: ArrayLike, rank: int) -> jax.Array:
    """x with trailing axes of size 1 up to ``rank`` (a model's field, with its batch's lanes
    or without, against arrays with sample axes)."""
    x = jnp.asarray(x)
    return pad_axes(x, rank - x.ndim)


def platform_position(geom: Geometry, pose: Float[ArrayLike, "6 ..."]) -> Float[Array, "3 ..."]:
    """(3, ...) origin of the platform frame in the base frame, `[x, y, h0 + z]`, m, of poses
    (6, ...)."""
    return jnp.stack([pose[0], pose[1], (pose[2] + geom.home_height).astype(pose.dtype)])


def _plate(geom: Geometry, pose: ArrayLike) -> tuple[jax.Array, jax.Array]:
    """Plate rotation R (3, 3, 1, ...) and arms `r_i = R b_i` (3, 6, ...), m, of poses (6, ...)."""
    rotation = euler_zyx_to_matrix(pose[3:])[:, :, None]
    return rotation, matvec(rotation, pad_axes(platform_joints_local(geom).T, pose.ndim - 1))


def _crank_frame(geom: Geometry, cos_q: ArrayLike, sin_q: ArrayLike) -> tuple[jax.Array, ...]:
    """Unit crank arm `(D_i − A_i)/a` and arm normal `D_i'/a` (3, 6, ...) (the tip's direction
    of motion for a growing λ_i) of crank angles of cosines and sines (6, ...)."""
    beta = pad_axes(crank_directions(geom), cos_q.ndim - 1)
    cos_beta, sin_beta = jnp.cos(beta), jnp.sin(beta)
    arm = jnp.stack([cos_q * cos_beta, cos_q * sin_beta, sin_q])
    normal = jnp.stack([-sin_q * cos_beta, -sin_q * sin_beta, cos_q])
    return arm, normal


def _shafts(geom: Geometry, sample_ndim: int) -> jax.Array:
    """(3, 6, 1, ...) servo shaft centres A_i, m, with `sample_ndim` trailing axes."""
    return pad_axes(base_joints(geom).T, sample_ndim)


class Legs(NamedTuple):
    """Configuration of every leg at poses (6, ...); vectors (3, 6, ...), base frame, m.

    Attributes:
      rotation: (3, 3, 1, ...) plate rotation R.
      arms: `r_i = R b_i`, platform joint from the platform origin.
      rods: `u_i = B_i − D_i`, crank tip to platform joint.
      crank_angles: (6, ...) λ_i, rad, in (−π, π].
      reach_ratio: (6, ...) `Δ_i/ρ_i` of the IK (|·| ≤ 1 where the leg reaches).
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


# `legs` and `_loop_closure` are jitted so that a program which calls them many times (the
# dynamics, under jvp and vmap) traces each once per shape: the thesis's closed loop then
# lowers in 5.2 s instead of 6.8 s, and its forward-mode tuning gradient in 23 s instead of 41 s.
@jax.jit
def legs(geom: Geometry, pose: Float[ArrayLike, "6 ..."]) -> Legs:
    """The `Legs` at poses (6, ...) by the closed-form IK (SPEC §2, thesis Eq. 2-24…2-27).

    With `l_i = B_i − A_i`: `n_i cos λ_i + m_i sin λ_i = Δ_i`, `Δ_i = |l_i|² + a² − s²`,
    `m_i = 2a l_iz`, `n_i = 2a (l_ix cos β_i + l_iy sin β_i)`; `λ_i = ψ_i − φ_i` with
    `sin ψ_i = Δ_i/ρ_i` (clipped to ±1 where the leg does not reach; `cos ψ_i` of the sign of
    `geom.branch`), `ρ_i = sqrt(m_i² + n_i²)` and `φ_i = atan2(n_i, m_i)`. Its cosine and sine
    follow by the difference formulas, then one atan2 a leg (an XLA:CPU atan2 or asin costs
    ~50 multiply-adds). Differentiated through `_crank_solution`'s derivative, written out.
    """
    sample_ndim = pose.ndim - 1
    rotation, arms = _plate(geom, pose)
    leg = platform_position(geom, pose)[:, None] + arms - _shafts(geom, sample_ndim)
    a = geom.crank_length
    beta = pad_axes(crank_directions(geom), sample_ndim)
    delta = dot(leg, leg) + a**2 - geom.rod_length**2
    m = 2 * a * leg[2]
    n = 2 * a * (leg[0] * jnp.cos(beta) + leg[1] * jnp.sin(beta))
    ratio, angle, cos_q, sin_q = _crank_solution(geom.branch, m, n, delta)
    crank_arm, crank_normal = _crank_frame(geom, cos_q, sin_q)
    rods = leg - a * crank_arm
    return Legs(rotation, arms, rods, angle, ratio, crank_arm, crank_normal)


@functools.partial(jax.custom_jvp, nondiff_argnums=(0,))
def _crank_solution(branch: int, m: ArrayLike, n: ArrayLike, delta: ArrayLike):
    """``(Δ/ρ, λ, cos λ, sin λ)`` (each (6, ...)) of `n cos λ + m sin λ = Δ` on ``branch``
    (±1), for m, n, Δ (6, ...), m²: `legs`'s closed form.

    Its derivative is written out (`_crank_solution_jvp`): `λ̇ = ψ̇ − φ̇` with
    `ψ̇ = (Δ/ρ)˙ / cos ψ` and `φ̇ = (m ṅ − n ṁ)/ρ²`, a few operations a leg where autodiff of
    the closed form chains through the square root, the clip, the difference formulas and the
    atan2 (the same values where the leg reaches). Where the ratio is clipped, ψ stays at ±π/2
    (ψ̇ = 0), where the closed form's derivative is NaN (0 · ∞ at the square root of 0).
    """
    inv_rho = jax.lax.rsqrt(m**2 + n**2)
    ratio = delta * inv_rho
    sin_psi = jnp.clip(ratio, -1.0, 1.0)
    cos_psi = branch * jnp.sqrt(1.0 - sin_psi**2)
    cos_phi, sin_phi = m * inv_rho, n * inv_rho
    cos_q = cos_psi * cos_phi + sin_psi * sin_phi
    sin_q = sin_psi * cos_phi - cos_psi * sin_phi
    angle = jnp.arctan2(sin_q, cos_q)
    angle = jnp.where(angle <= -np.pi, angle + 2 * np.pi, angle)  # −π (a signed zero) is π
    return ratio, angle, cos_q, sin_q


@_crank_solution.defjvp
def _crank_solution_jvp(branch, primals, tangents):
    (m, n, delta), (m_dot, n_dot, delta_dot) = primals, tangents
    ratio, angle, cos_q, sin_q = solution = _crank_solution(branch, m, n, delta)
    rho_squared = m**2 + n**2
    inv_rho = jax.lax.rsqrt(rho_squared)
    ratio_dot = (delta_dot - ratio * (m * m_dot + n * n_dot) * inv_rho) * inv_rho
    reaches = jnp.abs(ratio) < 1.0  # elsewhere sin ψ is clipped to ±1: ψ̇ = 0
    cos_psi = branch * jnp.sqrt(jnp.where(reaches, 1.0 - ratio**2, 1.0))
    angle_dot = jnp.where(reaches, ratio_dot / cos_psi, 0.0) - (m * n_dot - n * m_dot) / rho_squared
    return solution, (ratio_dot, angle_dot, -sin_q * angle_dot, cos_q * angle_dot)


def _platform_joints(geom: Geometry, pose: ArrayLike) -> jax.Array:
    """(3, 6, ...) platform joint centres B_i in the base frame, m, for poses (6, ...)."""
    return platform_position(geom, pose)[:, None] + _plate(geom, pose)[1]


def _crank_tips(geom: Geometry, q: ArrayLike) -> jax.Array:
    """(3, 6, ...) crank-tip joint centres D_i in the base frame, m, for crank angles (6, ...)."""
    arm, _ = _crank_frame(geom, jnp.cos(q), jnp.sin(q))
    return _shafts(geom, q.ndim - 1) + geom.crank_length * arm


def platform_joints(geom: Geometry, pose: Float[ArrayLike, "6"]) -> Float[Array, "6 3"]:
    """(6, 3) platform joint centres B_i in the base frame, m, for pose (6,)."""
    return _platform_joints(geom, pose).T


def crank_tips(geom: Geometry, q: Float[ArrayLike, "6"]) -> Float[Array, "6 3"]:
    """(6, 3) crank-tip joint centres D_i in the base frame, m, for crank angles q (6,) rad."""
    return _crank_tips(geom, q).T


@jax.custom_jvp
def inverse_kinematics(geom: Geometry, pose: Float[ArrayLike, "6 ..."]) -> Float[Array, "6 ..."]:
    """Crank angles that place the platform at `pose`, in closed form (SPEC §2, `legs`).

    `λ_i = asin(Δ_i/ρ_i) − atan2(n_i, m_i)` on branch +1, `π − asin(Δ_i/ρ_i) − atan2(n_i, m_i)`
    on branch −1, with `ρ_i = sqrt(m_i² + n_i²)`. Unreachable legs (|Δ/ρ| > 1) get the angle at
    the clipped ratio; check `ik_margin`.

    Derivatives (in the pose and in the geometry, of any order) follow from the loop closure
    `φ_i = |B_i − D_i(λ_i)|² − l² = 0` by the implicit function theorem,
    `λ̇_i = −φ̇_i|_λ / (∂φ_i/∂λ_i)` (`_closure_jvp`): the same values as differentiating the
    closed form, without the chain through the square root, `atan2` and the angle wrap, which
    costs several times more to evaluate.

    Args:
      geom: hexapod geometry.
      pose: (6,) [x, y, z] m, [γ, β, α] rad (or (6, ...), sample axes trailing).

    Returns:
      (6,) crank angles λ_i in (−π, π], rad ((6, ...) for poses (6, ...)).
    """
    return legs(geom, pose).crank_angles


@jax.jit
def _loop_closure(geom: Geometry, pose: ArrayLike, q: ArrayLike) -> jax.Array:
    """(6, ...) `φ_i = |B_i − D_i|² − l²`, m²: zero where crank angles q (6, ...) reach poses
    (6, ...)."""
    rods = _platform_joints(geom, pose) - _crank_tips(geom, q)
    return jnp.sum(rods**2, axis=0) - geom.rod_length**2


@inverse_kinematics.defjvp
def _closure_jvp(primals, tangents):
    geom, pose = primals
    geom_dot, pose_dot = tangents
    q = inverse_kinematics(geom, pose)
    _, explicit = jax.jvp(lambda g, x: _loop_closure(g, x, q), (geom, pose), (geom_dot, pose_dot))
    _, per_angle = jax.jvp(lambda a: _loop_closure(geom, pose, a), (q,), (jnp.ones_like(q),))
    return q, -explicit / per_angle


def ik_margin(geom: Geometry, pose: Float[ArrayLike, "6 ..."]) -> Float[Array, "6 ..."]:
    """(6,) reachability margin `1 − |Δ_i/ρ_i|` (thesis Eq. 2-27) of pose (6,) ((6, ...) of
    poses (6, ...)): > 0 iff leg i reaches."""
    return 1.0 - jnp.abs(legs(geom, pose).reach_ratio)


def rod_in_joint_frames(
    geom: Geometry, legs: Legs
) -> tuple[Float[Array, "3 6 ..."], Float[Array, "3 6 ..."]]:
    """Unit rod directions (3, 6, ...), crank tip → plate, in each crank's frame and the plate's.

    A crank's frame has axes (arm, shaft axis, arm normal in the crank plane).
    """
    rod = legs.rods / geom.rod_length
    axes = pad_axes(crank_axes(geom).T, rod.ndim - 2)
    in_crank = jnp.stack([dot(rod, legs.crank_arm), dot(rod, axes), dot(rod, legs.crank_normal)])
    in_plate = matvec(jnp.swapaxes(legs.rotation, 0, 1), rod)
    return in_crank, in_plate


def angle_between(u: ArrayLike, v: ArrayLike, axis: int = -1) -> jax.Array:
    """Angles, rad, between vectors u, v whose 3 components lie along ``axis``; differentiable
    at 0 (the angle's sine is floored at 1e-15)."""
    sine = jnp.sqrt(jnp.maximum(jnp.sum(jnp.cross(u, v, axis=axis) ** 2, axis=axis), 1e-30))
    return jnp.arctan2(sine, jnp.sum(u * v, axis=axis))


def joint_cone_angles(geom: Geometry, pose: Float[ArrayLike, "6"]) -> Float[Array, "6 2"]:
    """Deflection of each spherical joint from its housing axis, rad.

    Each joint's housing is mounted along the rod's direction at home (the usual practice,
    which centres the joint's cone on the home pose): the crank-tip housing is fixed in its
    crank, the platform housing in the plate. The deflection is the angle between the rod
    and that axis, 0 at home.

    Args:
      geom: hexapod geometry.
      pose: (6,) pose.

    Returns:
      (6, 2) angles, rad: column 0 the crank-tip joints, column 1 the platform joints.
    """
    now = rod_in_joint_frames(geom, legs(geom, pose))
    home = rod_in_joint_frames(geom, legs(geom, jnp.zeros_like(pose)))
    return jnp.stack([angle_between(u, v, axis=0) for u, v in zip(now, home, strict=True)], -1)


def jacobian(geom: Geometry, pose: Float[ArrayLike, "6"]) -> Float[Array, "6 6"]:
    """(6, 6) `J = ∂q/∂X` (rad per m / rad per rad), exact by forward-mode autodiff."""
    return jax.jacfwd(inverse_kinematics, argnums=1)(geom, pose)


def jacobian_dot(
    geom: Geometry, pose: Float[ArrayLike, "6"], pose_dot: Float[ArrayLike, "6"]
) -> Float[Array, "6 6"]:
    """(6, 6) `dJ/dt` along a motion through `pose` (6,) with velocity `pose_dot` (6,)."""
    return jax.jvp(lambda x: jacobian(geom, x), (pose,), (pose_dot,))[1]


def joint_motion(
    geom: Geometry,
    pose: Float[ArrayLike, "6"],
    pose_dot: Float[ArrayLike, "6"],
    pose_ddot: Float[ArrayLike, "6"],
) -> tuple[Float[Array, "6"], Float[Array, "6"], Float[Array, "6"]]:
    """Crank angles, speeds and accelerations along a task-space motion.

    `q̇ = J Ẋ`, `q̈ = J Ẍ + J̇ Ẋ`, evaluated by nested forward-mode autodiff of the IK.

    Args:
      geom: hexapod geometry.
      pose, pose_dot, pose_ddot: (6,) pose and its first two time derivatives (SI).

    Returns:
      q (6,) rad, q̇ (6,) rad/s, q̈ (6,) rad/s².
    """

    def speed(x, x_dot):
        return jax.jvp(lambda y: inverse_kinematics(geom, y), (x,), (x_dot,))

    (q, q_dot), (_, q_ddot) = jax.jvp(speed, (pose, pose_dot), (pose_dot, pose_ddot))
    return q, q_dot, q_ddot


_STEP_SCALES = 0.5 ** np.arange(7)


class FKInfo(NamedTuple):
    """Diagnostics of a forward-kinematics solve.

    Attributes:
      converged: () bool, max |IK(X) − q| below tolerance.
      residual: () max |IK(X) − q| at the solution, rad.
      iterations: () int, Newton iterations taken.
    """

    converged: jax.Array
    residual: jax.Array
    iterations: jax.Array


def forward_kinematics(
    geom: Geometry,
    q: Float[ArrayLike, "6"],
    guess: Float[ArrayLike, "6"] | None = None,
    *,
    max_iterations: int = 30,
    tolerance: float | None = None,
) -> tuple[Float[Array, "6"], FKInfo]:
    """Platform pose from crank angles, by Newton iteration on the closed-form IK.

    Newton steps `X ← X − J(X)⁻¹ (IK(X) − q)` from `guess` (home if None), halved up to six
    times until the residual falls (`FKInfo.iterations` counts Newton steps). The solution is
    differentiable in `q` and in `geom` through the implicit function theorem
    (`lax.custom_root`), not by unrolling the iteration.

    Args:
      geom: hexapod geometry.
      q: (6,) crank angles, rad.
      guess: (6,) starting pose; home (zeros) if None.
      max_iterations: Newton iteration cap.
      tolerance: convergence threshold on max |IK(X) − q|, rad; default 1e4·eps of q's dtype.

    Returns:
      pose (6,), and an `FKInfo`.
    """
    q = jnp.asarray(q)
    if guess is None:
        guess = jnp.zeros(6, q.dtype)
    tol = 1e4 * jnp.finfo(q.dtype).eps if tolerance is None else tolerance

    def residual(pose):
        return wrap_angle(inverse_kinematics(geom, pose) - q)

    def newton(f, x0):
        def keep_going(carry):
            _, r, k = carry
            return (jnp.max(jnp.abs(r)) > tol) & (k < max_iterations)

        def step(carry):
            x, r, k = carry
            direction = jnp.linalg.solve(jax.jacfwd(f)(x), r)
            # Backtracking: the longest of the steps 1, 1/2, …, 1/64 that lowers the residual
            # (a full step can leave the reachable region, where the IK is clipped).
            trials = x[None, :] - _STEP_SCALES[:, None].astype(x.dtype) * direction[None, :]
            norms = jax.vmap(lambda xt: jnp.max(jnp.abs(f(xt))))(trials)
            better = jnp.isfinite(norms) & (norms < jnp.max(jnp.abs(r)))
            x = trials[jnp.where(jnp.any(better), jnp.argmax(better), _STEP_SCALES.size - 1)]
            return x, f(x), k + 1

        x, r, k = jax.lax.while_loop(keep_going, step, (x0, f(x0), jnp.asarray(0)))
        # Diagnostics travel as floats: custom_root's JVP cannot carry bool or int aux.
        return x, (jnp.max(jnp.abs(r)), k.astype(x.dtype))

    def tangent_solve(g, y):
        return jnp.linalg.solve(jax.jacfwd(g)(y), y)

    pose, (err, iterations) = jax.lax.custom_root(
        residual, guess, newton, tangent_solve, has_aux=True
    )
    err = jax.lax.stop_gradient(err)
    info = FKInfo(converged=err <= tol, residual=err, iterations=iterations.astype(int))
    return pose, info


def check_reachable(geom: Geometry, pose: Float[ArrayLike, "6"]) -> None:
    """Raise `UnreachablePoseError` naming each leg whose IK margin is ≤ 0 at `pose`.

    For input checking at the edges (CLI, files); never call inside traced code.

    Args:
      geom: hexapod geometry.
      pose: (6,) pose, SI.
    """
    margin = np.asarray(ik_margin(geom, jnp.asarray(pose, dtype=float)))
    bad = np.flatnonzero(~(margin > 0))
    if bad.size:
        legs = ", ".join(f"leg {i + 1} (margin {margin[i]:+.4f})" for i in bad)
        with np.errstate(over="ignore"):  # a pose of 1e308 mm is shown as it is, or inf
            shown = np.concatenate([np.asarray(pose[:3]) * 1e3, np.degrees(pose[3:])])
        shown = [round(float(value), 3) for value in shown]  # Python's round: no overflow
        raise UnreachablePoseError(
            f"pose [x, y, z mm, roll, pitch, yaw deg] = {shown} is unreachable: "
            f"{legs}; a leg reaches only where its margin 1 − |Δ/ρ| is > 0"
        )
