"""Which decision variables of a front sit on a face of the decision box (SPEC §4).

The box (`hexjax.planning.trajectory.decision_bounds`: each increment ``C_n`` and each knot
interval ``Δt_j`` between two bounds) is the planner's choice, not the mechanism's. A member
whose intervals sit at their lower bound might move faster in a wider box: its motion time may
then be the box's, not the servo's speed, acceleration and torque limits'. The swarm and
the polish clip to the box exactly, so "at a bound" is within a small share of the box's
width (`BOUND_RTOL`), which also holds a float32 search's rounding of the bounds.
"""

from typing import NamedTuple

import numpy as np

from hexjax.planning.trajectory import N_DECISION, N_DOF, N_INCREMENTS

__all__ = ["BOUND_RTOL", "GROUPS", "BoundContacts", "bound_contacts", "fastest_feasible"]

BOUND_RTOL = 1e-6  # a variable within this share of its box's width of a bound is at it
# The decision vector's groups (`hexjax.planning.trajectory.decode`'s layout).
GROUPS = {
    "increment": slice(0, N_DOF * N_INCREMENTS),  # C_3 … C_7 of each pose coordinate
    "interval": slice(N_DOF * N_INCREMENTS, N_DECISION),  # Δt_1 … Δt_6, s
}


class BoundContacts(NamedTuple):
    """The decision variables at a bound, of every member of a front (or of several fronts).

    Attributes:
      lower: (..., 36) bool, the variable at its lower bound.
      upper: (..., 36) bool, at its upper bound.
    """

    lower: np.ndarray
    upper: np.ndarray

    @property
    def intervals_at_lower(self) -> np.ndarray:
        """(...,) int: the member's knot intervals ``Δt_j`` at their lower bound. With one, its
        motion time may be the box's rather than the limits'; with all six, it is the least
        the box allows (six times the lower bound)."""
        return np.asarray(np.sum(self.lower[..., GROUPS["interval"]], axis=-1))

    def members(self) -> dict[str, dict[str, int]]:
        """Members with a variable of each group at each bound: ``{"interval": {"lower": n,
        "upper": n}, "increment": {…}}``."""
        return {
            group: {
                side: int(np.sum(at[..., columns].any(axis=-1)))
                for side, at in (("lower", self.lower), ("upper", self.upper))
            }
            for group, columns in GROUPS.items()
        }


def bound_contacts(
    decisions: np.ndarray, lower: np.ndarray, upper: np.ndarray, rtol: float = BOUND_RTOL
) -> BoundContacts:
    """The decision variables that sit at a bound, within ``rtol`` of the box's width.

    Args:
      decisions: (..., 36) decision vectors (increments, intervals s); NaN rows (padding) are
        at no bound.
      lower, upper: (36,) the box (`hexjax.planning.trajectory.decision_bounds`), lower <
        upper.
      rtol: the share of ``upper − lower`` within which a variable is at a bound.

    Returns:
      The `BoundContacts`.
    """
    decisions, lower, upper = (np.asarray(a, float) for a in (decisions, lower, upper))
    reach = rtol * (upper - lower)
    return BoundContacts(decisions <= lower + reach, decisions >= upper - reach)


def fastest_feasible(objectives: np.ndarray, violation: np.ndarray) -> np.ndarray:
    """Row of the fastest feasible member of each front; -1 where none is feasible.

    Args:
      objectives: (..., k, 3) objectives (time s first); NaN rows (padding) count as
        infeasible.
      violation: (..., k) constraint violation, feasible where ≤ 0.

    Returns:
      (...,) int row indices.
    """
    time = np.where(np.asarray(violation) <= 0, np.asarray(objectives)[..., 0], np.inf)
    return np.where(np.isfinite(time).any(axis=-1), time.argmin(axis=-1), -1)
