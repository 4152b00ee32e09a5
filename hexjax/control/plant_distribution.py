"""A distribution of plants and running conditions, for tuning that holds off its training set.

A `Mismatch` names what a deployed hexapod may differ in from the controller's nominal model:
the plate's mass (a scale and a payload), servo friction, lag and bias beyond the nominal,
the disturbance, and the encoders (resolution in bits, angle and speed noise). The same
NamedTuple holds one draw (every leaf ()), a batch of draws ((S,) leaves) or the ranges of a
distribution ((2,) leaves: low, high). `sample` draws uniformly from the ranges (encoder bits
as whole numbers), `corners` gives the ranges' extremes, and `plants` turns draws into the
closed loop's plant `Model`s and `Scenario`s, as `hexjax.config.convert.plant_model` and
`scenario` build one from a config.
"""

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from hexjax.control.closed_loop import Scenario
from hexjax.mechanism.dynamics import Model

__all__ = ["N_CORNERS", "Mismatch", "corners", "plants", "sample"]


class Mismatch(NamedTuple):
    """What a plant differs in from the nominal model; SI, leaves () a draw, (S,) a batch, or
    (2,) [low, high] ranges.

    Attributes:
      platform_mass_scale: the plate's mass × this.
      payload_mass: an unmodelled payload at the plate's COM, kg.
      viscous_friction: servo viscous friction beyond the nominal, N·m·s/rad.
      coulomb_friction: servo Coulomb friction beyond the nominal, N·m.
      torque_lag: time constant of the servo's first-order torque lag, s.
      torque_bias: constant error of every servo's torque, N·m.
      disturbance_amplitude: A of τ_d = A sin(2π t / T), N·m.
      disturbance_period: T, s.
      encoder_bits: the encoders' resolution, 2π / 2^bits rad a count.
      encoder_noise: σ of the angle noise, rad.
      speed_noise: σ of the speed noise, rad/s.
    """

    platform_mass_scale: jax.Array
    payload_mass: jax.Array
    viscous_friction: jax.Array
    coulomb_friction: jax.Array
    torque_lag: jax.Array
    torque_bias: jax.Array
    disturbance_amplitude: jax.Array
    disturbance_period: jax.Array
    encoder_bits: jax.Array
    encoder_noise: jax.Array
    speed_noise: jax.Array


N_CORNERS = 2 + 2 * len(Mismatch._fields)  # the draws `corners` gives


def sample(key: jax.Array, ranges: Mismatch, count: int) -> Mismatch:
    """``count`` draws, each field uniform in its [low, high] range (encoder bits whole).

    Args:
      key: PRNG key.
      ranges: (2,) [low, high] a field, low ≤ high.
      count: S, the draws.

    Returns:
      the draws, (S,) a field.
    """
    keys = jax.random.split(key, len(Mismatch._fields))
    draws = {}
    for field, k in zip(Mismatch._fields, keys, strict=True):
        low, high = getattr(ranges, field)
        if field == "encoder_bits":  # whole numbers low..high, each as likely
            draws[field] = jnp.floor(jax.random.uniform(k, (count,), minval=low, maxval=high + 1))
            draws[field] = jnp.minimum(draws[field], high)
        else:
            draws[field] = jax.random.uniform(k, (count,), minval=low, maxval=high)
    return Mismatch(**draws)


def corners(ranges: Mismatch) -> Mismatch:
    """The extremes of the ranges: every field at its low end, every field at its high end,
    then each field alone at its low and at its high end with the others at their midpoints;
    `N_CORNERS` = 2 + 2F draws (F fields), (2 + 2F,) a field."""
    fields = Mismatch._fields
    low, high = (jnp.stack([getattr(ranges, f)[i] for f in fields]) for i in (0, 1))
    middle = 0.5 * (low + high)
    if "encoder_bits" in fields:  # whole bits
        bits = fields.index("encoder_bits")
        middle = middle.at[bits].set(jnp.floor(middle[bits]))
    alone = [middle.at[i].set(end[i]) for i in range(len(fields)) for end in (low, high)]
    rows = jnp.stack([low, high, *alone])  # (2 + 2F, F)
    return Mismatch(*rows.T)


def plants(nominal: Model, base: Scenario, draws: Mismatch) -> tuple[Model, Scenario]:
    """The plant `Model`s and `Scenario`s of draws (leaves (S,), or () for one).

    The plate's mass is `nominal.platform_mass × scale + payload`, the friction the nominal
    plus the draw's; the torque limit and divergence bound are `base`'s.

    Args:
      nominal: the controller's model.
      base: the scenario whose torque limit and divergence bound every draw keeps.
      draws: the `Mismatch` draws.

    Returns:
      (plant models, scenarios), each leaf with the draws' leading axes.
    """

    def one(draw: Mismatch) -> tuple[Model, Scenario]:
        plant = nominal.replace(
            platform_mass=nominal.platform_mass * draw.platform_mass_scale + draw.payload_mass,
            viscous_friction=nominal.viscous_friction + draw.viscous_friction,
            coulomb_friction=nominal.coulomb_friction + draw.coulomb_friction,
        )
        scenario = base._replace(
            disturbance_amplitude=draw.disturbance_amplitude,
            disturbance_period=draw.disturbance_period,
            encoder_resolution=2 * math.pi * 2.0 ** (-draw.encoder_bits),
            encoder_noise=draw.encoder_noise,
            speed_noise=draw.speed_noise,
            torque_lag=draw.torque_lag,
            torque_bias=draw.torque_bias,
        )
        return plant, scenario

    batch_ndim = jnp.ndim(draws.platform_mass_scale)
    mapped = one
    for _ in range(batch_ndim):
        mapped = jax.vmap(mapped)
    return mapped(draws)
