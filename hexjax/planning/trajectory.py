"""The thesis's trajectory parametrisation and the planner's objectives (SPEC §4–§5).

A candidate motion from a pose ``P_0`` to a pose ``P_e`` is a quintic clamped B-spline per
pose coordinate with 11 control points on the time knots (thesis Eq. 3-11)

    {0, 0, 0, 0, 0, 0, t_1, t_2, t_3, t_4, t_5, t_6, t_6, t_6, t_6, t_6, t_6},

``t_k = Δt_1 + … + Δt_k``. Its decision vector (`decode`) holds, per pose coordinate, five
positive increments ``C_3 … C_7`` that place the inner control points by the summation
method (Eq. 3-13), then the six time intervals ``Δt_1 … Δt_6``.

For one candidate, `evaluate_motion` samples the pose, its derivatives, the crank angles,
speeds and accelerations and the torques at ``N`` instants evenly spaced over ``[0, t_6]``,
all exact (`hexjax.mechanism.path_dynamics`: the loop closure's time derivatives and the
virtual-power torques, no finite differences); `objectives` and `margins` reduce them to the three
objectives and the per-sample constraint margins. Everything acts on one candidate;
`hexjax.planning.candidate` evaluates one and makes the MOPSO problem of them.
"""

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from hexjax.mechanism import path_dynamics
from hexjax.mechanism.dynamics import Model
from hexjax.mechanism.motion import Motion
from hexjax.mechanism.workspace import PoseLimits, pose_margins
from hexjax.planning.bspline import BSpline, sample, sample_spans

DEGREE = 5  # quintic (thesis Eq. 3-7)
N_DOF = 6  # pose coordinates x, y, z, γ, β, α
N_REPEATED = 3  # control points pinned at each end: start and stop at rest (Eq. 3-9/3-10)
N_INCREMENTS = 5  # C_3 … C_7 per pose coordinate (Eq. 3-13)
N_INTERVALS = 6  # Δt_1 … Δt_6 (Eq. 3-12)
N_CTRL = 2 * N_REPEATED + N_INCREMENTS  # 11 control points d_0 … d_10
N_DECISION = N_DOF * N_INCREMENTS + N_INTERVALS  # 36
OBJECTIVE_NAMES = ("time_s", "path_length", "mean_abs_torque_Nm")


def decode(
    decision: Float[ArrayLike, "36"], start: Float[ArrayLike, "6"], end: Float[ArrayLike, "6"]
) -> BSpline:
    """The B-spline of a decision vector (thesis Eq. 3-9…3-13).

    Layout: ``decision[5 j : 5 j + 5]`` are the increments ``C_3 … C_7`` of pose
    coordinate j (j = 0 … 5: x, y, z, γ, β, α), ``decision[30:36]`` the intervals
    ``Δt_1 … Δt_6``. Per coordinate the cumulative sums ``D_i = C_3 + … + C_i``
    (i = 3 … 7) place the inner control points at

        d_i = P_0 + (D_i / D_7) (P_e − P_0),      i = 3 … 7,

    so ``P_0 = d_0 = d_1 = d_2 ≤ d_3 ≤ … ≤ d_7 = d_8 = d_9 = d_10 = P_e`` (in the direction
    of ``P_e − P_0``): each coordinate moves monotonically, without retrogression, and
    only the ratios of the increments matter (``d_7 = P_e`` always, as in the thesis).
    Time knots are the cumulative sums ``t_k`` of the intervals (Eq. 3-11).

    Args:
      decision: (36,) increments (> 0, dimensionless) and intervals (> 0, s).
      start: (6,) ``P_0``, [x, y, z] m and [γ, β, α] rad.
      end: (6,) ``P_e``, same units.

    Returns:
      Degree-5 `BSpline` with (17,) knots, s, and (11, 6) control points (pose units).
    """
    increments = decision[: N_DOF * N_INCREMENTS].reshape(N_DOF, N_INCREMENTS)
    cumulative = jnp.cumsum(increments, axis=1)
    fraction = cumulative / cumulative[:, -1:]  # (6, 5) D_i / D_7
    inner = start[None, :] + fraction.T * (end - start)[None, :]
    pinned = (N_REPEATED, N_DOF)
    ctrl = jnp.concatenate([jnp.broadcast_to(start, pinned), inner, jnp.broadcast_to(end, pinned)])
    return BSpline(clamped_knots(jnp.cumsum(decision[N_DOF * N_INCREMENTS :])), ctrl, DEGREE)


def clamped_knots(times: Float[ArrayLike, " k"]) -> Float[Array, " m"]:
    """The clamped quintic knot vector ``{0 ×6, t_1 … t_{k−1}, t_k ×6}`` of the span ends
    ``times (k,)`` = ``t_1 … t_k``, s (increasing, t_k the motion's end): k knot spans,
    k + 5 control points."""
    times = jnp.asarray(times)
    end = jnp.broadcast_to(times[-1], (DEGREE + 1,))
    return jnp.concatenate([jnp.zeros(DEGREE + 1, times.dtype), times[:-1], end])


def decision_bounds(
    increment: tuple[float, float], interval: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """(36,) lower and upper bounds of the decision vector.

    Args:
      increment: [lo, hi] of each ``C_n``, dimensionless, 0 < lo < hi.
      interval: [lo, hi] of each ``Δt_j``, s, 0 < lo < hi.
    """
    n = N_DOF * N_INCREMENTS
    lower = np.concatenate([np.full(n, increment[0]), np.full(N_INTERVALS, interval[0])])
    upper = np.concatenate([np.full(n, increment[1]), np.full(N_INTERVALS, interval[1])])
    return lower, upper


class MotionLimits(NamedTuple):
    """Everything a motion must respect, SI; a pytree of arrays.

    Attributes:
      pose: reach, servo angle, spherical-joint cone and type II limits (per pose).
      box: (6, 2) [lo, hi] of each pose coordinate, the task-space workspace box.
      speed: () largest |λ̇_i|, rad/s.
      acceleration: () largest |λ̈_i|, rad/s².
      torque: () largest |τ_i|, N·m.
    """

    pose: PoseLimits
    box: jax.Array
    speed: jax.Array
    acceleration: jax.Array
    torque: jax.Array


class Margins(NamedTuple):
    """Normalised margins of each constraint at each sample, each (N,); > 0 where it holds.

    Attributes:
      reach: least IK margin ``1 − |Δ/ρ|`` over the legs (thesis Eq. 2-27).
      servo_angle: ``1 − max_i |λ_i| / λ_max``.
      joint_cone: least ``cone limit − deflection`` over the 12 spherical joints, over
        the smaller of the two cone limits.
      type2: type II measure minus its threshold.
      workspace: least distance to a face of the box over the coordinates, as a fraction
        of that coordinate's box width.
      speed: ``1 − max_i |λ̇_i| / λ̇_max``.
      acceleration: ``1 − max_i |λ̈_i| / λ̈_max``.
      torque: ``1 − max_i |τ_i| / τ_max``.
    """

    reach: jax.Array
    servo_angle: jax.Array
    joint_cone: jax.Array
    type2: jax.Array
    workspace: jax.Array
    speed: jax.Array
    acceleration: jax.Array
    torque: jax.Array


def sample_times(spline: BSpline, n_samples: int) -> Float[Array, " N"]:
    """(N,) instants evenly spaced over ``[0, t_6]`` (normalised time ``k / (N − 1)``), s."""
    return jnp.linspace(0.0, 1.0, n_samples, dtype=spline.knots.dtype) * spline.knots[-1]


def quadrature_rule(
    spline: BSpline, n_nodes: int
) -> tuple[Float[Array, "k nodes"], Float[Array, "k nodes"]]:
    """Gauss–Legendre nodes and weights on every knot span of ``[0, t_6]``.

    ``n_nodes`` nodes per span integrate a polynomial of degree ``2 n_nodes − 1`` on it
    exactly: ``∫_0^{t_6} y dt ≈ Σ_k Σ_j w[k, j] y(t_k + offsets[k, j])``, ``t_k`` the start of
    span k (`span_ends`).

    Args:
      spline: the trajectory (its knots give the spans, all of positive length).
      n_nodes: nodes per span (static).

    Returns:
      ``(offsets, weights)``, each (n_spans, n_nodes): the nodes as offsets from their span's
      start, and their weights, s.
    """
    nodes, weights = (
        jnp.asarray(x, spline.knots.dtype) for x in np.polynomial.legendre.leggauss(n_nodes)
    )
    ends = span_ends(spline)
    half = 0.5 * (ends[1:] - ends[:-1])[:, None]  # (n_spans, 1)
    return half * (1.0 + nodes[None, :]), half * weights[None, :]


def low_fidelity_motion(
    model: Model, spline: BSpline, n_nodes: int
) -> tuple[Motion, Float[Array, " N"]]:
    """The motion at the instants of `evaluate_quadrature`, and their quadrature weights.

    The instants are the inner knots ``t_1 … t_5``, then the `quadrature_rule`'s nodes span
    by span: N = n_spans − 1 + n_spans · n_nodes. Each is sampled on its own span's
    polynomial (`hexjax.planning.bspline.sample_spans`).

    Args:
      model: dynamic model (its geometry gives the kinematics).
      spline: pose trajectory, (6,)-valued, of degree >= 2.
      n_nodes: Gauss–Legendre nodes per knot span (static).

    Returns:
      ``(motion, weights)``: the `Motion` at the N instants and their (N,) weights, s (0 at
      the knots).
    """
    offsets, weights = quadrature_rule(spline, n_nodes)
    offsets = jnp.concatenate([jnp.zeros_like(offsets[:, :1]), offsets], axis=1)
    weights = jnp.concatenate([jnp.zeros_like(weights[:, :1]), weights], axis=1)

    def instants(x):  # (n_spans, 1 + n_nodes, ...) -> (N, ...): span starts but t_0, then nodes
        return jnp.concatenate([x[1:, 0], x[:, 1:].reshape(-1, *x.shape[2:])])

    t = instants(span_ends(spline)[:-1, None] + offsets)
    pose = (instants(x) for x in sample_spans(spline, offsets))
    return sampled_motion(model, t, *pose), instants(weights)


def span_ends(spline: BSpline) -> Float[Array, " k"]:
    """(n_spans + 1,) the distinct knots ``0, t_1, …, t_6``, s."""
    return spline.knots[spline.degree : spline.ctrl.shape[0] + 1]


def evaluate_motion(model: Model, spline: BSpline, n_samples: int) -> Motion:
    """Pose, crank motion and torques of a trajectory at ``n_samples`` instants.

    Args:
      model: dynamic model (its geometry gives the kinematics).
      spline: pose trajectory, (6,)-valued, of degree >= 2.
      n_samples: N >= 2 (static).

    Returns:
      The `Motion`.
    """
    return motion_at(model, spline, sample_times(spline, n_samples))


def motion_at(model: Model, spline: BSpline, t: Float[ArrayLike, " N"]) -> Motion:
    """Pose, crank motion and torques of a trajectory at the instants ``t (N,)``, s.

    Args:
      model: dynamic model (its geometry gives the kinematics).
      spline: pose trajectory, (6,)-valued, of degree >= 2.
      t: (N,) instants, s (clamped to the spline's interval).

    Returns:
      The `Motion`.
    """
    return sampled_motion(model, t, *sample(spline, t))


def sampled_motion(
    model: Model, t: ArrayLike, pose: ArrayLike, pose_dot: ArrayLike, pose_ddot: ArrayLike
) -> Motion:
    """The `Motion` of a pose curve sampled at ``t (N,)``: ``pose`` and its two time
    derivatives, each (N, 6), with the crank motion and torques
    (`hexjax.mechanism.path_dynamics`)."""
    cranks = path_dynamics.crank_motion(model, pose.T, pose_dot.T, pose_ddot.T)
    return Motion(t, pose, pose_dot, pose_ddot, *(x.T for x in cranks))


def _trapezoid(y: ArrayLike, t: ArrayLike) -> jax.Array:
    """() ∫ y dt by the trapezoid rule, for samples y (N,) at t (N,)."""
    return jnp.sum(0.5 * (y[1:] + y[:-1]) * jnp.diff(t))


def _speed(motion: Motion, characteristic_length: ArrayLike) -> jax.Array:
    """(N,) ``sqrt(|ṗ|² + L² |θ̇|²)``, m/s: the pose curve's speed (see `path_length`)."""
    squared = motion.pose_dot**2
    return jnp.sqrt(
        jnp.sum(squared[:, :3], axis=1) + characteristic_length**2 * jnp.sum(squared[:, 3:], axis=1)
    )


def path_length(motion: Motion, characteristic_length: Float[ArrayLike, ""]) -> Float[Array, ""]:
    """() arc length of the pose curve, m, rotations weighted by a length L (SPEC §5).

    ``∫ sqrt(|ṗ|² + L² |θ̇|²) dt`` with ṗ the translation rate and θ̇ the Euler-angle rates,
    by the trapezoid rule over the samples.
    """
    return _trapezoid(_speed(motion, characteristic_length), motion.t)


def objectives(
    motion: Motion, characteristic_length: Float[ArrayLike, ""], n_samples: ArrayLike | None = None
) -> Float[Array, "3"]:
    """(3,) the planner's objectives, all minimised (thesis Eq. 3-18…3-20, SPEC §5).

    ``[t_6 s, path length m (see `path_length`), mean |τ| N·m over samples and servos]``.

    Args:
      motion: the motion at N uniform samples.
      characteristic_length: () L, m (see `path_length`).
      n_samples: () the samples that count, when only the first ones do and the rest repeat
        the last (`padded_times`); None: all N.
    """
    if n_samples is None:
        torque = jnp.mean(jnp.abs(motion.tau))
    else:
        counted = jnp.arange(motion.t.shape[0]) < n_samples
        torque = jnp.sum(jnp.where(counted[:, None], jnp.abs(motion.tau), 0.0)) / (
            n_samples * motion.tau.shape[1]
        )
    return jnp.stack([motion.t[-1], path_length(motion, characteristic_length), torque])


def padded_times(spline: BSpline, n_samples: ArrayLike, capacity: int) -> Float[Array, " capacity"]:
    """(capacity,) ``n_samples`` instants evenly spaced over ``[0, t_6]``, then ``t_6`` repeated.

    One array shape for any count up to ``capacity``: the repeated last sample adds nothing
    to the trapezoid of `path_length` nor to an extremum of `margins`.
    """
    k = jnp.minimum(jnp.arange(capacity), n_samples - 1)
    return k / (n_samples - 1) * spline.knots[-1]


def quadrature_objectives(
    motion: Motion,
    weights: Float[ArrayLike, " N"],
    duration: Float[ArrayLike, ""],
    characteristic_length: Float[ArrayLike, ""],
) -> Float[Array, "3"]:
    """(3,) the `objectives` as integrals by a quadrature rule over the motion's instants.

    ``[t_6, ∫ speed dt, (1 / t_6) ∫ mean_i |τ_i| dt]``: the time-continuous path length and
    mean |τ| that the uniform samples of `objectives` approximate.

    Args:
      motion: the motion at the rule's N instants.
      weights: (N,) quadrature weights, s (0 at instants that are not nodes).
      duration: () t_6, s.
      characteristic_length: () L, m (see `path_length`).
    """
    torque = jnp.mean(jnp.abs(motion.tau), axis=1)
    return jnp.stack(
        [
            duration,
            jnp.sum(weights * _speed(motion, characteristic_length)),
            jnp.sum(weights * torque) / duration,
        ]
    )


def margins(model: Model, limits: MotionLimits, motion: Motion) -> Margins:
    """The normalised constraint `Margins` of every sample of a motion."""
    pose = pose_margins(model.geometry, limits.pose, motion.pose.T)
    lo, hi = limits.box[:, 0], limits.box[:, 1]
    to_faces = jnp.minimum(motion.pose - lo[None, :], hi[None, :] - motion.pose)

    def usage(values, limit):
        return 1.0 - jnp.max(jnp.abs(values), axis=1) / limit

    return Margins(
        reach=pose.reach,
        servo_angle=pose.servo_angle / limits.pose.angle_limit,
        joint_cone=pose.joint_cone / jnp.min(limits.pose.cone_limit),
        type2=pose.type2,
        workspace=jnp.min(to_faces / (hi - lo)[None, :], axis=1),
        speed=usage(motion.q_dot, limits.speed),
        acceleration=usage(motion.q_ddot, limits.acceleration),
        torque=usage(motion.tau, limits.torque),
    )


def least_margins(margins: Margins) -> dict[str, float]:
    """Each constraint's least margin over the samples (> 0: it holds throughout), by name."""
    return {name: float(np.min(m)) for name, m in margins._asdict().items()}


def constraint_violation(margins: Margins, required: Margins | None = None) -> Float[Array, ""]:
    """() total violation: ``Σ max(0, −margin)`` over every constraint and sample.

    ``required``: () least margin of each constraint (default 0), as ``Σ max(0, r − margin)``.
    """
    if required is None:
        return sum(jnp.sum(jnp.maximum(-m, 0.0)) for m in margins)
    return sum(jnp.sum(jnp.maximum(r - m, 0.0)) for m, r in zip(margins, required, strict=True))
