"""The 6-RSS mechanism (SPEC §1): joint layout of base and plate, as a JAX pytree.

Leg i (0-based here, 1-based in messages) has its servo shaft centre `A_i` on the base circle
at angle `μ_i`, a crank of length `a` turning in a vertical plane of horizontal direction
`β_i`, and a rod of length `s` to the platform joint `B_i^P` on the plate circle at angle
`ζ_i`. Joints come in three pairs 120° apart (thesis Eq. 2-22/2-23):

    μ_i = 2π/3·j − π/2 ∓ μ/2,   ζ_i = 2π/3·j − π/2 ∓ ζ/2     (− odd legs, + even legs)

and the crank planes of the two legs of a pair are mirrored: `β_i = μ_i ∓ c`, with `c` the
crank-plane angle measured from the radial direction (c = 90°: cranks tangent to the base
circle, pointing away from their pair's centre).
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from hexjax.runtime.pytree import register_dataclass

N_LEGS = 6
# −1 for odd legs (1, 3, 5), +1 for even legs (2, 4, 6), in 0-based order.
LEG_SIDE = np.array([-1.0, 1.0, -1.0, 1.0, -1.0, 1.0])
# Pair index j of each leg.
LEG_PAIR = np.array([0, 0, 1, 1, 2, 2])
# Global angular offset of the pairs (thesis Eq. 2-22: −π/2).
PAIR_OFFSET = -np.pi / 2
# A () parameter, SI: an array or a Python number (a pytree leaf of the dataclasses below).
Scalar = Float[ArrayLike, ""]


@register_dataclass
@dataclasses.dataclass(frozen=True)
class Geometry:
    """Kinematic parameters of the hexapod. Array fields are pytree leaves (differentiable).

    Attributes:
      base_radius: () r_b, radius of the circle of servo shaft centres, m.
      platform_radius: () r_p, radius of the circle of platform joints, m.
      base_pair_angle: () μ, angle between the two shaft centres of a pair, rad.
      platform_pair_angle: () ζ, angle between the two platform joints of a pair, rad.
      crank_length: () a, shaft axis to crank-tip joint centre, m.
      rod_length: () s, joint centre to joint centre, m.
      crank_plane_angle: () c, crank plane direction measured from the radial direction, rad.
      home_height: () h0, height of the platform frame above the base frame at home, m.
      branch: static ±1, the IK assembly branch (SPEC §2): +1 takes `asin(Δ/ρ)`,
        −1 takes `π − asin(Δ/ρ)`.
    """

    base_radius: Scalar
    platform_radius: Scalar
    base_pair_angle: Scalar
    platform_pair_angle: Scalar
    crank_length: Scalar
    rod_length: Scalar
    crank_plane_angle: Scalar
    home_height: Scalar
    branch: int = dataclasses.field(default=1, metadata=dict(static=True))

    def replace(self, **changes) -> "Geometry":
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)


def _like(x: ArrayLike, constant: np.ndarray) -> jax.Array:
    """A numpy constant in the float type of ``x``, so that a float32 geometry stays float32
    with float64 on."""
    return jnp.asarray(constant, jnp.result_type(x))


def _pair_angles(pair_angle: ArrayLike) -> jax.Array:
    """(6,) angular positions, rad, of the joints of three pairs of separation `pair_angle`."""
    centres = 2 * np.pi / 3 * LEG_PAIR + PAIR_OFFSET
    return _like(pair_angle, centres) + _like(pair_angle, LEG_SIDE) * pair_angle / 2


def base_angles(geom: Geometry) -> Float[Array, "6"]:
    """(6,) μ_i, angular positions of the servo shaft centres on the base circle, rad."""
    return _pair_angles(geom.base_pair_angle)


def platform_angles(geom: Geometry) -> Float[Array, "6"]:
    """(6,) ζ_i, angular positions of the platform joints on the plate circle, rad."""
    return _pair_angles(geom.platform_pair_angle)


def crank_directions(geom: Geometry) -> Float[Array, "6"]:
    """(6,) β_i, horizontal direction of each crank plane (crank at λ = 0), rad."""
    return base_angles(geom) + _like(geom.crank_plane_angle, LEG_SIDE) * geom.crank_plane_angle


def crank_axes(geom: Geometry) -> Float[Array, "6 3"]:
    """(6, 3) unit shaft axes: a positive λ_i turns crank i about axis i (right hand rule)."""
    beta = crank_directions(geom)
    return jnp.stack([jnp.sin(beta), -jnp.cos(beta), jnp.zeros_like(beta)], axis=-1)


def base_joints(geom: Geometry) -> Float[Array, "6 3"]:
    """(6, 3) servo shaft centres A_i in the base frame, m."""
    mu = base_angles(geom)
    r = geom.base_radius
    return jnp.stack([r * jnp.cos(mu), r * jnp.sin(mu), jnp.zeros_like(mu)], axis=-1)


def platform_joints_local(geom: Geometry) -> Float[Array, "6 3"]:
    """(6, 3) platform joint centres B_i^P in the platform frame, m."""
    zeta = platform_angles(geom)
    r = geom.platform_radius
    return jnp.stack([r * jnp.cos(zeta), r * jnp.sin(zeta), jnp.zeros_like(zeta)], axis=-1)


def level_home_height(geom: Geometry) -> Float[Array, ""]:
    """() platform height, m, at which every crank is horizontal (λ_i = 0) at home.

    NaN where the rod is too short to reach the plate from a horizontal crank.
    """
    beta = crank_directions(geom)
    tip = base_joints(geom)[0, :2] + geom.crank_length * jnp.stack(
        [jnp.cos(beta[0]), jnp.sin(beta[0])]
    )
    gap = platform_joints_local(geom)[0, :2] - tip
    return jnp.sqrt(geom.rod_length**2 - jnp.sum(gap**2))
