"""A plant that changes during a run: a payload picked up or put down, friction rising.

A `PlantChange` is data of a `hexjax.control.closed_loop.Scenario`: at time t_c the plate's
mass steps by the payload picked up (or put down), and the servos' friction rises to its new
value over a ramp. `shift_at` gives the `PlantShift` in effect at a time — what the plant
differs in from its own model then — by `jnp.where` on t ≥ t_c, so a vmapped batch mixes
changing and steady plants (a steady one's shift is zero) in one program; `shifted` applies a
shift to a plant `Model`. The controller is told nothing: its adaptive gains (K̇_p, K̇_d,
thesis Eq. 4-37/4-38) are what can follow the change.
"""

from typing import NamedTuple

import jax
import jax.numpy as jnp
from jaxtyping import ArrayLike, Float

from hexjax.mechanism.dynamics import Model

__all__ = ["PlantChange", "PlantShift", "shift_at", "shifted", "steady"]


class PlantShift(NamedTuple):
    """What a plant differs in from its `Model` at one instant; () leaves, SI.

    Attributes:
      payload_mass: mass added at the plate's COM, kg (negative: a payload put down).
      viscous_friction: servo viscous friction added, N·m·s/rad.
      coulomb_friction: servo Coulomb friction added, N·m.
    """

    payload_mass: jax.Array
    viscous_friction: jax.Array
    coulomb_friction: jax.Array


class PlantChange(NamedTuple):
    """A change of the plant during a run; () leaves (or with a batch's leading axes), SI.

    Attributes:
      time: t_c, when the change starts, s.
      friction_ramp: the friction reaches its new value linearly over this long after t_c, s;
        0 at once (a step). The payload always steps at t_c.
      shift: the `PlantShift` in effect once the change is complete.
    """

    time: jax.Array
    friction_ramp: jax.Array
    shift: PlantShift


def steady() -> PlantChange:
    """The `PlantChange` of a plant that never changes: a zero shift at t = 0."""
    zero = jnp.zeros(())
    return PlantChange(zero, zero, PlantShift(zero, zero, zero))


def shift_at(change: PlantChange, t: Float[ArrayLike, ""]) -> PlantShift:
    """The `PlantShift` in effect at time t (s): zero before t_c; from t_c the whole payload
    and the fraction min(1, (t − t_c) / ramp) of the friction's rise (all of it for ramp 0)."""
    started = t >= change.time
    ramp = change.friction_ramp
    progress = jnp.where(ramp > 0, (t - change.time) / jnp.where(ramp > 0, ramp, 1.0), 1.0)
    friction = jnp.where(started, jnp.clip(progress, 0.0, 1.0), 0.0)
    full = change.shift
    return PlantShift(
        payload_mass=jnp.where(started, full.payload_mass, 0.0),
        viscous_friction=friction * full.viscous_friction,
        coulomb_friction=friction * full.coulomb_friction,
    )


def shifted(model: Model, shift: PlantShift) -> Model:
    """The plant `Model` under a shift: the payload at the plate's COM (its mass added, the
    plate's inertia about its COM unchanged), the friction added to the servos'."""
    return model.replace(
        platform_mass=model.platform_mass + shift.payload_mass,
        viscous_friction=model.viscous_friction + shift.viscous_friction,
        coulomb_friction=model.coulomb_friction + shift.coulomb_friction,
    )
