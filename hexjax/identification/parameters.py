"""What a fit may change in the plant, how it maps onto the analytic model, and its coordinates.

`PlantParameters` holds every fittable quantity in SI (one pytree, every field an array leaf);
`plant_model` maps it onto a nominal `hexjax.mechanism.dynamics.Model` the way the simulated
plant's mismatch is modelled (`hexjax.config.convert.plant_model`: the plate's mass scaled, a
payload added, the servo friction set), and the servo's lag and bias and the encoders' zero
offsets are read by the closed loop's own `servo_torque` and `encoders` conventions.

A fit moves only the free fields, each in coordinates where its constraint holds by
construction (`Free`): a mass scale, a lag and the inertias' second moments as logarithms
(positive), the rest as they are, every coordinate boxed by bounds. The plate's inertia about
its COM is `I = tr(Σ) 1 − Σ` with `Σ = diag(exp(l))` the second moments of its mass along the
platform axes (a log-eigen form with the principal axes held at the platform's), so that its
principal moments are positive and obey the triangle inequalities: physically consistent.
"""

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hexjax.mechanism.dynamics import Model

__all__ = [
    "FIELDS",
    "Free",
    "PlantParameters",
    "Space",
    "bounds",
    "coordinate_names",
    "from_coordinates",
    "in_units",
    "logarithmic",
    "nominal_parameters",
    "plant_model",
    "second_moments",
    "to_coordinates",
]

N_JOINTS = 6


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class PlantParameters:
    """Every quantity a fit can change, SI.

    Attributes:
      platform_mass_scale: () factor on the nominal plate mass.
      platform_com: (3,) the plate's COM, platform frame, m.
      platform_moments: (3,) second moments Σ_ii = ∫ r_i² dm of the plate about its COM along
        the platform axes, kg·m²; its inertia is `tr(Σ) 1 − Σ`.
      payload_mass: () a point payload, kg.
      payload_position: (3,) where it sits, platform frame, m.
      crank_inertia_scale: () factor on each crank's inertia about its shaft (rotor included).
      rod_mass_scale: () factor on each rod's mass.
      viscous_friction: (6,) b per servo, N·m·s/rad.
      coulomb_friction: (6,) F_c per servo, N·m.
      torque_lag: () first-order lag of the applied torque, s (`closed_loop.servo_torque`).
      torque_bias: () constant torque added to every servo's, N·m.
      encoder_offset: (6,) what each encoder reads at a true angle of zero, rad.
    """

    platform_mass_scale: jax.Array
    platform_com: jax.Array
    platform_moments: jax.Array
    payload_mass: jax.Array
    payload_position: jax.Array
    crank_inertia_scale: jax.Array
    rod_mass_scale: jax.Array
    viscous_friction: jax.Array
    coulomb_friction: jax.Array
    torque_lag: jax.Array
    torque_bias: jax.Array
    encoder_offset: jax.Array

    def replace(self, **changes) -> "PlantParameters":
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)


# Each field's coordinate ("log": log of the value, "linear": the value itself).
FIELDS = {
    "platform_mass_scale": "log",
    "platform_com": "linear",
    "platform_moments": "log",
    "payload_mass": "linear",
    "payload_position": "linear",
    "crank_inertia_scale": "log",
    "rod_mass_scale": "log",
    "viscous_friction": "linear",
    "coulomb_friction": "linear",
    "torque_lag": "log",
    "torque_bias": "linear",
    "encoder_offset": "linear",
}
_AXES = ("x", "y", "z")


class Free(NamedTuple):
    """One field the fit moves, within [lower, upper] (SI, the field's own units).

    Attributes:
      name: a field of `PlantParameters`.
      lower, upper: bounds of each of its values (a log coordinate needs lower > 0).
      shared: a (6,) field moved as one value for every joint.
    """

    name: str
    lower: float
    upper: float
    shared: bool = False


Space = tuple[Free, ...]  # the free fields, in order; static (hashable)


def second_moments(inertia: jax.Array) -> jax.Array:
    """(3,) Σ_ii of a (3, 3) inertia's diagonal, `(tr I)/2 − I_ii`, kg·m²."""
    diagonal = jnp.diagonal(inertia)
    return 0.5 * jnp.sum(diagonal) - diagonal


def nominal_parameters(model: Model, torque_lag: float, min_moment: float = 1e-6):
    """The `PlantParameters` of a nominal model: no payload, its friction, no bias or offset.

    Args:
      model: the nominal dynamic model.
      torque_lag: the lag to start from, s (> 0: its coordinate is a logarithm).
      min_moment: floor of the plate's second moments, kg·m² (a flat plate's normal one is 0,
        whose logarithm is not finite).
    """
    dtype = model.platform_mass.dtype
    joints = lambda value: jnp.broadcast_to(jnp.asarray(value, dtype), (N_JOINTS,))
    return PlantParameters(
        platform_mass_scale=jnp.ones((), dtype),
        platform_com=jnp.asarray(model.platform_com, dtype),
        platform_moments=jnp.maximum(second_moments(model.platform_inertia), min_moment),
        payload_mass=jnp.zeros((), dtype),
        payload_position=jnp.asarray(model.platform_com, dtype),
        crank_inertia_scale=jnp.ones((), dtype),
        rod_mass_scale=jnp.ones((), dtype),
        viscous_friction=joints(model.viscous_friction),
        coulomb_friction=joints(model.coulomb_friction),
        torque_lag=jnp.asarray(torque_lag, dtype),
        torque_bias=jnp.zeros((), dtype),
        encoder_offset=joints(0.0),
    )


def _point_inertia(mass: jax.Array, offset: jax.Array) -> jax.Array:
    """(3, 3) inertia of a point mass at `offset` (3,) m, about the origin, kg·m²."""
    return mass * (
        jnp.vdot(offset, offset) * jnp.eye(3, dtype=offset.dtype) - jnp.outer(offset, offset)
    )


def plant_model(params: PlantParameters, nominal: Model) -> Model:
    """The nominal model with the plate, payload, cranks, rods and friction of `params`.

    The plate of mass `scale × m_p` at `platform_com` with inertia `tr(Σ) 1 − Σ` and the payload
    point mass combine, by parallel axes, into one body about their common COM; with the
    payload at the plate's COM and the nominal moments this is `convert.plant_model`'s plant.
    """
    plate = nominal.platform_mass * params.platform_mass_scale
    mass = plate + params.payload_mass
    com = (plate * params.platform_com + params.payload_mass * params.payload_position) / mass
    moments = params.platform_moments
    inertia = (
        jnp.sum(moments) * jnp.eye(3, dtype=moments.dtype)
        - jnp.diag(moments)
        + _point_inertia(plate, params.platform_com - com)
        + _point_inertia(params.payload_mass, params.payload_position - com)
    )
    return nominal.replace(
        platform_mass=mass,
        platform_com=com,
        platform_inertia=inertia,
        crank_inertia=nominal.crank_inertia * params.crank_inertia_scale,
        rotor_inertia=nominal.rotor_inertia * params.crank_inertia_scale,
        rod_mass=nominal.rod_mass * params.rod_mass_scale,
        viscous_friction=params.viscous_friction,
        coulomb_friction=params.coulomb_friction,
    )


def _size(free: Free, value) -> int:
    return 1 if free.shared else int(np.size(value))


def _forward(name: str, value):
    return jnp.log(value) if FIELDS[name] == "log" else value


def _inverse(name: str, z):
    return jnp.exp(z) if FIELDS[name] == "log" else z


def to_coordinates(space: Space, params: PlantParameters) -> jax.Array:
    """(n,) the free fields' coordinates (a shared field's first value), in `space`'s order."""
    parts = []
    for free in space:
        value = jnp.ravel(getattr(params, free.name))
        parts.append(_forward(free.name, value[:1] if free.shared else value))
    return jnp.concatenate(parts) if parts else jnp.zeros(0)


def from_coordinates(space: Space, z: jax.Array, base: PlantParameters) -> PlantParameters:
    """`base` with the free fields set from their coordinates `z` (n,), as `to_coordinates`
    lays them out."""
    changes, start = {}, 0
    for free in space:
        old = getattr(base, free.name)
        size = _size(free, old)
        value = _inverse(free.name, z[start : start + size])
        changes[free.name] = jnp.broadcast_to(value, (np.size(old),)).reshape(np.shape(old))
        start += size
    return base.replace(**changes)


def bounds(space: Space, base: PlantParameters) -> tuple[np.ndarray, np.ndarray]:
    """(n,) lower and upper bounds of the coordinates."""
    lower, upper = [], []
    for free in space:
        size = _size(free, getattr(base, free.name))
        lo, hi = (
            (np.log(free.lower), np.log(free.upper))
            if FIELDS[free.name] == "log"
            else (free.lower, free.upper)
        )
        lower += [lo] * size
        upper += [hi] * size
    return np.asarray(lower, float), np.asarray(upper, float)


def coordinate_names(space: Space, base: PlantParameters) -> list[str]:
    """A name for each coordinate: the field, with its axis or joint where it has several
    (`platform_com.x`, `encoder_offset.3`; a shared field's name alone)."""
    names = []
    for free in space:
        size = _size(free, getattr(base, free.name))
        if size == 1:
            names.append(free.name)
        elif size == 3:
            names += [f"{free.name}.{axis}" for axis in _AXES]
        else:
            names += [f"{free.name}.{i + 1}" for i in range(size)]
    return names


def logarithmic(names: list[str]) -> np.ndarray:
    """(n,) bool: whether each coordinate (named as `coordinate_names` names it) is the
    logarithm of its field's value."""
    return np.array([FIELDS[name.split(".")[0]] == "log" for name in names], bool)


def in_units(names: list[str], z: np.ndarray, errors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n,) each coordinate's value and standard error in its field's units, SI, from the
    coordinates ``z`` (n,) and their errors (n,): a log coordinate's value, not its log, and
    its error to first order (value × the log's error)."""
    log = logarithmic(names)
    values = np.where(log, np.exp(z), z)
    return values, np.where(log, values, 1.0) * errors
