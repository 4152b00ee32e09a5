"""The dynamics in crank coordinates (thesis Eq. 4-1), the form the controllers use (SPEC §7).

`M(q) q̈ + C(q, q̇) q̇ + G(q) = τ − F(q̇) + τ_d` from the task-space terms of
`hexjax.mechanism.dynamics.task_space` through the Jacobian `J = ∂q/∂X`: `M = J⁻ᵀ M_t J⁻¹`.
The disturbance's sign is `hexjax.mechanism.dynamics`'s (its module docstring).
"""

from typing import NamedTuple

import jax
import jax.numpy as jnp
from jaxtyping import ArrayLike, Float

from hexjax.mechanism.dynamics import Model, task_space

__all__ = ["JointSpaceDynamics", "joint_space"]


class JointSpaceDynamics(NamedTuple):
    """Terms of `M(q) q̈ + C(q, q̇) q̇ + G(q) = τ − F(q̇) + τ_d` (thesis Eq. 4-1; sign of τ_d as
    in the module docstring), in crank coordinates, SI.

    Attributes:
      mass_matrix: (6, 6) `M = J⁻ᵀ M_t J⁻¹`, kg·m².
      coriolis_forces: (6,) `C q̇ = J⁻ᵀ (h_v − M_t J⁻¹ J̇ Ẋ)`, N·m, with `h_v` the velocity part of h.
      gravity_forces: (6,) `G = J⁻ᵀ ∂V/∂X`, N·m.
    """

    mass_matrix: jax.Array
    coriolis_forces: jax.Array
    gravity_forces: jax.Array


def joint_space(
    model: Model, pose: Float[ArrayLike, "6"], pose_dot: Float[ArrayLike, "6"]
) -> JointSpaceDynamics:
    """The dynamics in crank coordinates at a state, for the controllers (SPEC §7).

    Args:
      model: dynamic model.
      pose, pose_dot: (6,) pose and velocity, SI.

    Returns:
      `JointSpaceDynamics` (M, C q̇, G).
    """
    terms = task_space(model, pose, pose_dot)
    jac_inv = jnp.linalg.inv(terms.jacobian)
    return JointSpaceDynamics(
        mass_matrix=jac_inv.T @ terms.mass_matrix @ jac_inv,
        coriolis_forces=jac_inv.T
        @ (terms.velocity_forces - terms.mass_matrix @ jac_inv @ terms.crank_drift),
        gravity_forces=jac_inv.T @ terms.gravity_forces,
    )
