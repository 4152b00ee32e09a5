"""One candidate's evaluation and the MOPSO problem it makes (SPEC §5, §8.1).

`evaluate` gives a decision vector's objectives and constraint violation from its motion at
uniform samples (`hexjax.planning.trajectory.evaluate_motion`), `evaluate_quadrature` at low
fidelity (Gauss–Legendre nodes on the knot spans); `problem` wraps either for
`hexjax.moo.mopso`, which vmaps it over the swarm, with the model, limits and poses as its
data (`PlanningData`), so that every problem of the same sizes shares one program.
"""

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
from jaxtyping import Array, ArrayLike, Float

from hexjax.mechanism.dynamics import Model
from hexjax.moo.mopso import Problem
from hexjax.planning.trajectory import (
    Margins,
    MotionLimits,
    constraint_violation,
    decode,
    evaluate_motion,
    low_fidelity_motion,
    margins,
    objectives,
    quadrature_objectives,
)

__all__ = ["PlanningData", "candidate_evaluator", "evaluate", "evaluate_quadrature", "problem"]


def evaluate(
    model: Model,
    limits: MotionLimits,
    start: Float[ArrayLike, "6"],
    end: Float[ArrayLike, "6"],
    n_samples: int,
    decision: Float[ArrayLike, "36"],
) -> tuple[Float[Array, "3"], Float[Array, ""]]:
    """Objectives and constraint violation of one candidate.

    Args:
      model: dynamic model.
      limits: motion limits.
      start, end: (6,) ``P_0`` and ``P_e``, SI.
      n_samples: samples per trajectory (static).
      decision: (36,) decision vector (see `decode`).

    Returns:
      ``(f (3,), cv ())``: `objectives` and `constraint_violation`.
    """
    motion = evaluate_motion(model, decode(decision, start, end), n_samples)
    length = limits.pose.characteristic_length
    return objectives(motion, length), constraint_violation(margins(model, limits, motion))


def evaluate_quadrature(
    model: Model,
    limits: MotionLimits,
    start: Float[ArrayLike, "6"],
    end: Float[ArrayLike, "6"],
    n_nodes: int,
    decision: Float[ArrayLike, "36"],
    required: Margins | None = None,
) -> tuple[Float[Array, "3"], Float[Array, ""]]:
    """Objectives and constraint violation of one candidate at low fidelity (SPEC §8.1).

    The integral objectives by Gauss–Legendre quadrature with ``n_nodes`` nodes on each knot
    span (`quadrature_objectives`), the constraints at those nodes and at the inner knots
    ``t_1 … t_5``: a few dozen instants instead of `evaluate`'s uniform samples. The start
    and end, at rest at ``P_0`` and ``P_e``, are the same for every candidate and left to the
    full-fidelity evaluation (they also hold the zero speeds, where ∇|ṗ| is undefined).

    Args:
      model, limits, start, end, decision: as `evaluate`.
      n_nodes: Gauss–Legendre nodes per knot span (static).
      required: least margins (`constraint_violation`); default 0.

    Returns:
      ``(f (3,), cv ())``, as `evaluate`; cv sums over the rule's instants. Differentiable in
      ``decision``.
    """
    spline = decode(decision, start, end)
    motion, weights = low_fidelity_motion(model, spline, n_nodes)
    length = limits.pose.characteristic_length
    f = quadrature_objectives(motion, weights, spline.knots[-1], length)
    return f, constraint_violation(margins(model, limits, motion), required)


class PlanningData(NamedTuple):
    """What one planning problem's evaluation reads: the `hexjax.moo.mopso.Problem` data."""

    model: Model
    limits: MotionLimits
    start: jax.Array  # (6,) P_0, SI
    end: jax.Array  # (6,) P_e, SI


@functools.lru_cache
def candidate_evaluator(n_samples: int, quadrature_nodes: int | None = None):
    """``evaluate(data, decision)`` of one candidate with a `PlanningData`: `evaluate` at
    ``n_samples``, or `evaluate_quadrature` with ``quadrature_nodes`` nodes a knot span (low
    fidelity) when that is given.

    One function object per sample count and node count, so that every planning problem of
    those counts, of any model or target, shares one compiled program.
    """

    def evaluate_candidate(data: PlanningData, decision: ArrayLike):
        if quadrature_nodes is None:
            return evaluate(data.model, data.limits, data.start, data.end, n_samples, decision)
        return evaluate_quadrature(
            data.model, data.limits, data.start, data.end, quadrature_nodes, decision
        )

    return evaluate_candidate


def problem(
    model: Model,
    limits: MotionLimits,
    start: Float[ArrayLike, "6"],
    end: Float[ArrayLike, "6"],
    n_samples: int,
    lower: Float[ArrayLike, "36"],
    upper: Float[ArrayLike, "36"],
    batch_size: int | None = 1,
    n_devices: int = 1,
    quadrature_nodes: int | None = None,
) -> Problem:
    """The planning problem from ``start`` to ``end`` as a `hexjax.moo.mopso.Problem`.

    Model, limits and poses are its data (arrays): problems of the same ``n_samples``,
    ``quadrature_nodes``, ``batch_size`` and ``n_devices`` share one compilation, and stack
    into a sweep.
    Candidates are evaluated at ``n_samples`` uniform samples (`evaluate`), or at low fidelity
    with ``quadrature_nodes`` nodes a knot span (`evaluate_quadrature`) when that is given.
    ``batch_size`` candidates are evaluated together (None: the whole swarm); one at a time
    keeps a candidate's (n_samples, …) intermediates in cache, which measured fastest on CPU.
    The swarm is dealt out over ``n_devices`` devices (see `hexjax.moo.mopso.Problem`).
    """
    data = PlanningData(model, limits, jnp.asarray(start), jnp.asarray(end))
    return Problem(
        candidate_evaluator(n_samples, quadrature_nodes),
        jnp.asarray(lower),
        jnp.asarray(upper),
        data=data,
        batch_size=batch_size,
        n_devices=n_devices,
    )
