"""A distribution of plants and running conditions, for tuning that holds off its training set.

A `Mismatch` names what a deployed hexapod may differ in from the controller's nominal model:
the plate's mass (a scale and a payload), servo friction, lag and bias beyond the nominal,
the disturbance, the encoders (resolution in bits, angle and speed noise), and how the plant
changes during the run (`hexjax.control.plant_change`: at a fraction of the run the payload
becomes another, picked up or put down, and the friction rises, over a ramp). The same
NamedTuple holds one draw (every leaf ()), a batch of draws ((S,) leaves) or the ranges of a
distribution ((2,) leaves: low, high). `sample` draws uniformly from the ranges (encoder bits
as whole numbers; a given share of the draws changing, the others steady), `corners` gives the
ranges' extremes, and `plants` turns draws into the closed loop's plant `Model`s and
`Scenario`s, as `hexjax.config.convert.plant_model` and `scenario` build one from a config.
"""

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from hexjax.control.closed_loop import Scenario
from hexjax.control.plant_change import PlantChange, PlantShift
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
      change_at: when the plant changes, a fraction of the run.
      payload_mass_after: the payload from then on, kg (more than `payload_mass`: one picked
        up; less: put down; equal: none).
      viscous_friction_rise: what the viscous friction gains, N·m·s/rad.
      coulomb_friction_rise: what the Coulomb friction gains, N·m.
      friction_ramp: the friction's rise lasts this long, s (0: a step).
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
    change_at: jax.Array
    payload_mass_after: jax.Array
    viscous_friction_rise: jax.Array
    coulomb_friction_rise: jax.Array
    friction_ramp: jax.Array


N_CORNERS = 2 + 2 * len(Mismatch._fields)  # the draws `corners` gives


def sample(key: jax.Array, ranges: Mismatch, count: int, changing: float = 1.0) -> Mismatch:
    """``count`` draws, each field uniform in its [low, high] range (encoder bits whole), each
    draw's plant changing during the run with probability ``changing``; a steady draw keeps its
    payload (`payload_mass_after` = `payload_mass`) and its friction (rises 0).

    Args:
      key: PRNG key.
      ranges: (2,) [low, high] a field, low ≤ high.
      count: S, the draws.
      changing: the probability that a draw's plant changes, in [0, 1].

    Returns:
      the draws, (S,) a field.
    """
    key, changes_key = jax.random.split(key)
    keys = jax.random.split(key, len(Mismatch._fields))
    draws = {}
    for field, k in zip(Mismatch._fields, keys, strict=True):
        low, high = getattr(ranges, field)
        if field == "encoder_bits":  # whole numbers low..high, each as likely
            draws[field] = jnp.floor(jax.random.uniform(k, (count,), minval=low, maxval=high + 1))
            draws[field] = jnp.minimum(draws[field], high)
        else:
            draws[field] = jax.random.uniform(k, (count,), minval=low, maxval=high)
    changes = jax.random.uniform(changes_key, (count,)) < changing
    draws["payload_mass_after"] = jnp.where(
        changes, draws["payload_mass_after"], draws["payload_mass"]
    )
    for rise in ("viscous_friction_rise", "coulomb_friction_rise"):
        draws[rise] = jnp.where(changes, draws[rise], 0.0)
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


def plants(
    nominal: Model, base: Scenario, draws: Mismatch, duration: float
) -> tuple[Model, Scenario]:
    """The plant `Model`s and `Scenario`s of draws (leaves (S,), or () for one).

    The plate's mass is `nominal.platform_mass × scale + payload`, the friction the nominal
    plus the draw's; at `change_at × duration` the payload steps to `payload_mass_after` and
    the friction starts its rise (the scenario's `plant_change`); the torque limit and
    divergence bound are `base`'s.

    Args:
      nominal: the controller's model.
      base: the scenario whose torque limit and divergence bound every draw keeps.
      draws: the `Mismatch` draws.
      duration: of the runs, s.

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
            plant_change=PlantChange(
                time=draw.change_at * duration,
                friction_ramp=draw.friction_ramp,
                shift=PlantShift(
                    payload_mass=draw.payload_mass_after - draw.payload_mass,
                    viscous_friction=draw.viscous_friction_rise,
                    coulomb_friction=draw.coulomb_friction_rise,
                ),
            ),
        )
        return plant, scenario

    batch_ndim = jnp.ndim(draws.platform_mass_scale)
    mapped = one
    for _ in range(batch_ndim):
        mapped = jax.vmap(mapped)
    return mapped(draws)
