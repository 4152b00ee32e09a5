"""An excitation motion: the B-spline within the planner's limits that a fit learns most from.

The motion is the planner's quintic clamped B-spline per pose coordinate
(`hexjax.planning.trajectory`, SPEC §4), at rest at a pose at both ends (its first and last
three control points there), so that it can be run again and again; here on K + 1 equal knot
spans of a fixed duration, its decision vector the K inner control points of each
coordinate, each as a fraction of the workspace box's half-width from the rest pose (bounded
so that every control point, and so the curve, stays in the box). Its recording is what the
nominal plant gives when it follows the motion exactly: the encoders read its crank angles,
the servos are commanded its inverse-dynamics torques (`hexjax.mechanism.path_dynamics`, the
planner's), both at the control step, and the pose where the fit uses one.

Its information is D-optimality's (Fedorov, *Theory of optimal experiments*, 1972): the
log-determinant of the Gauss–Newton matrix of the fit's own residual (`shooting`) at the
nominal parameters, the windows' states eliminated (`least_squares.reduced_normal`), in the
coordinates scaled by their bounds' spans as the fit reports them (`fit.uncertainty`), plus
the identity: ``log det(S F S + I)``, the bounds a Gaussian prior of one span's σ, so that a
direction the data cannot fix (a payload at the plate's COM against its mass) counts 0
rather than −∞. `problem` makes the design the planner's MOPSO problem (`hexjax.moo.mopso`,
Coello 2004) with the one objective −information and the planner's constraint margins
(`hexjax.planning.trajectory.margins` at every control step, less the least margins
required) as its violation; `best` reads the repository's best member without violation. The
search needs the information's value only: its gradient would be reverse mode through the
forward-mode Jacobian of every window's RK4 steps, which XLA:CPU took 9 to 12 minutes to
compile (the value: under 1).
"""

import functools
from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from hexjax.identification import fit, least_squares, parameters, shooting
from hexjax.mechanism.dynamics import Model
from hexjax.mechanism.motion import Motion
from hexjax.moo import mopso
from hexjax.moo.problem import Problem
from hexjax.planning.bspline import BSpline
from hexjax.planning.trajectory import (
    DEGREE,
    N_DOF,
    N_REPEATED,
    Margins,
    MotionLimits,
    clamped_knots,
    constraint_violation,
    margins,
    motion_at,
)

__all__ = [
    "Excitation",
    "Information",
    "best",
    "decision_bounds",
    "evaluate",
    "gauss_newton",
    "information",
    "information_problem",
    "log_information",
    "motion",
    "problem",
    "spline",
]


class Information(NamedTuple):
    """How a motion's information is measured: the fit's residual, windows and scales.

    Attributes:
      residuals: the fit's block residuals (`shooting.residual_function`) of one recording.
      windows: that recording's windows.
      z: (n,) the free coordinates at the nominal parameters.
      span: (n,) each coordinate's bounds' span.
      use_pose: whether the recording has the pose (the fit uses it).
    """

    residuals: Callable
    windows: shooting.Windows
    z: jax.Array
    span: np.ndarray
    use_pose: bool


def information_problem(
    nominal: Model,
    space: parameters.Space,
    base: parameters.PlantParameters,
    settings: fit.Settings,
    dt: float,
    n_samples: int,
    use_pose: bool,
) -> Information:
    """The `Information` of a recording of ``n_samples`` control steps of ``dt`` s, fitted as
    `fit.identify` fits it: the free fields of ``space`` about ``base``, on ``nominal``, in
    ``settings``' windows and noise."""
    windows = shooting.window_starts(n_samples, settings.window_steps, settings.windows)
    residuals = shooting.residual_function(space, base, nominal, (windows,), settings.noise, dt)
    lower, upper = parameters.bounds(space, base)
    z = parameters.to_coordinates(space, base)
    return Information(residuals, windows, z, upper - lower, use_pose)


def gauss_newton(info: Information, motion: Motion) -> Float[Array, "n n"]:
    """(n, n) F, the fit's Gauss–Newton matrix of a recording of `motion`, in the free
    coordinates, the windows' states eliminated (`least_squares.reduced_normal`).

    The recording: the motion's crank angles, its torques commanded, its pose if
    ``info.use_pose``, at its N instants (the control steps); the windows start from its
    states.
    """
    starts = info.windows.starts
    states = jnp.concatenate([motion.pose[starts], motion.pose_dot[starts]], axis=1)
    pose = motion.pose if info.use_pose else None
    recording = shooting.Recording(q=motion.q, tau=motion.tau, pose=pose)
    lin = least_squares.linearise(info.residuals, info.z, states, (recording,))
    reduced, _, _ = least_squares.reduced_normal(lin)
    return 0.5 * (reduced + reduced.T)


def log_information(matrix: Float[ArrayLike, "n n"], span: Float[ArrayLike, " n"]):
    """() ``log det(S F S + I)`` nats of a Gauss–Newton matrix F (n, n), S = diag(span)."""
    scaled = matrix * jnp.outer(span, span) + jnp.eye(matrix.shape[0], dtype=matrix.dtype)
    return 2.0 * jnp.sum(jnp.log(jnp.diagonal(jnp.linalg.cholesky(scaled))))


def information(info: Information, motion: Motion) -> Float[Array, ""]:
    """() the information of a recording of `motion`, ``log det(S F S + I)`` nats."""
    return log_information(gauss_newton(info, motion), info.span)


class Excitation(NamedTuple):
    """An excitation's motion, as a pytree of arrays.

    Attributes:
      model: the nominal dynamic model.
      limits: the planner's motion limits.
      rest: (6,) the pose the motion starts and ends at, at rest, SI.
      required: least margins kept (`constraint_violation`).
      duration: () s.
    """

    model: Model
    limits: MotionLimits
    rest: jax.Array
    required: Margins
    duration: jax.Array


def _half_widths(limits: MotionLimits) -> jax.Array:
    """(6,) half of each coordinate's workspace box width, SI."""
    return 0.5 * (limits.box[:, 1] - limits.box[:, 0])


def spline(excitation: Excitation, decision: Float[ArrayLike, " d"]) -> BSpline:
    """The motion's B-spline: the rest pose, the K inner control points of `decision`
    ((K · 6,), point-major: ``decision[6 k + j]`` is coordinate j of point k, a fraction of
    its half-width from the rest pose), the rest pose; on K + 1 equal spans of the duration."""
    offsets = decision.reshape(-1, N_DOF) * _half_widths(excitation.limits)[None]
    inner = excitation.rest[None] + offsets
    rest = jnp.broadcast_to(excitation.rest, (N_REPEATED, N_DOF))
    ctrl = jnp.concatenate([rest, inner, rest])
    spans = ctrl.shape[0] - DEGREE
    times = excitation.duration * jnp.arange(1, spans + 1, dtype=ctrl.dtype) / spans
    return BSpline(clamped_knots(times), ctrl, DEGREE)


def decision_bounds(
    limits: MotionLimits, rest: ArrayLike, n_inner: int, amplitude: float
) -> tuple[np.ndarray, np.ndarray]:
    """(K · 6,) lower and upper bounds of the decision: each control point within
    ± ``amplitude`` half-widths of the rest pose and in the workspace box."""
    half = np.asarray(_half_widths(limits))
    box = np.asarray(limits.box)
    lower = np.maximum((box[:, 0] - np.asarray(rest)) / half, -amplitude)
    upper = np.minimum((box[:, 1] - np.asarray(rest)) / half, amplitude)
    return np.tile(lower, n_inner), np.tile(upper, n_inner)


def motion(excitation: Excitation, decision: Float[ArrayLike, " d"], dt: float, n_samples: int):
    """The `Motion` of `decision` at the N = ``n_samples`` control steps ``k dt`` (static)."""
    t = jnp.arange(n_samples, dtype=excitation.rest.dtype) * dt
    return motion_at(excitation.model, spline(excitation, decision), t)


def evaluate(
    info: Information,
    excitation: Excitation,
    decision: Float[ArrayLike, " d"],
    *,
    dt: float,
    n_samples: int,
) -> tuple[Float[Array, "1"], Float[Array, ""]]:
    """``(f (1,), cv ())`` of one decision: −information and the constraint violation of its
    motion at every control step, as `hexjax.moo.mopso` takes them."""
    moving = motion(excitation, decision, dt, n_samples)
    cv = constraint_violation(
        margins(excitation.model, excitation.limits, moving), excitation.required
    )
    return -information(info, moving)[None], cv


def problem(
    info: Information,
    excitation: Excitation,
    dt: float,
    n_samples: int,
    lower: ArrayLike,
    upper: ArrayLike,
    n_devices: int = 1,
) -> Problem:
    """The design as a `hexjax.moo.mopso.Problem` of the one objective −information, its data
    the `Excitation`, each candidate evaluated alone (`evaluate`: a recording's intermediates
    are large), the swarm dealt out over ``n_devices`` devices."""
    return Problem(
        functools.partial(evaluate, info, dt=dt, n_samples=n_samples),
        jnp.asarray(lower),
        jnp.asarray(upper),
        data=excitation,
        batch_size=1,
        n_devices=n_devices,
    )


def best(front: mopso.Result) -> int:
    """The row of the repository of most information without violation.

    Raises:
      ValueError: every member violates the limits.
    """
    feasible = np.flatnonzero(front.CV <= 0)
    if not feasible.size:
        raise ValueError("no excitation within the limits was found")
    return int(feasible[np.argmin(front.F[feasible, 0])])
