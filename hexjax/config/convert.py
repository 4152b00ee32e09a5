"""A validated `Config` → the pytrees the library takes, each built in one place.

The config's sections name their fields as the pytrees do, so most conversions are the
section's values as arrays (`_arrays`); the few that differ say how. What needs the
kinematics to check — the rods reach the home pose, within the servo's angle limit — is
checked here, where the geometry is built, and raises the same `ConfigError` as a bad value.
"""

import functools
import math
from typing import Any

import jax.numpy as jnp
import numpy as np

from hexjax.config.fields import Section
from hexjax.config.fitting import PlantDistributionSpec
from hexjax.config.schema import Config, ControlSpec, PlannerSpec
from hexjax.control import controllers, plant_change, tuning
from hexjax.control.closed_loop import Scenario
from hexjax.control.plant_distribution import Mismatch
from hexjax.errors import ConfigError
from hexjax.mechanism import kinematics
from hexjax.mechanism.dynamics import Model
from hexjax.mechanism.geometry import Geometry, level_home_height
from hexjax.mechanism.workspace import PoseLimits
from hexjax.moo.mopso import Params
from hexjax.planning.settings import PlannerSettings
from hexjax.planning.trajectory import MotionLimits

__all__ = [
    "controller",
    "controller_params",
    "geometry",
    "mismatch_ranges",
    "model",
    "motion_limits",
    "planner_settings",
    "plant_model",
    "pose_limits",
    "scenario",
    "tuning_constraint",
    "tuning_weights",
]


def _arrays(section: Section, names, dtype=float) -> dict[str, Any]:
    """`{name: section.name as an array}` for each name."""
    return {name: jnp.asarray(getattr(section, name), dtype=dtype) for name in names}


@functools.lru_cache(maxsize=32)
def geometry(config: Config) -> Geometry:
    """The `Geometry` of `config.geometry`, its home pose checked (float64 leaves if x64 is on).

    A null `home_height` is the height at which every crank is horizontal at home.

    Raises:
      ConfigError: the rods cannot reach the home pose, or reach it past the servo's limit.
    """
    spec = config.geometry
    arrays = set(Geometry.__dataclass_fields__) - {"home_height", "branch"}
    geom = Geometry(
        **_arrays(spec, sorted(arrays)), home_height=jnp.asarray(np.nan), branch=spec.branch
    )
    home_height = level_home_height(geom) if spec.home_height is None else spec.home_height
    geom = geom.replace(home_height=jnp.asarray(home_height, dtype=float))
    _check_home(geom, config.servo.angle_limit)
    return geom


def _check_home(geom: Geometry, angle_limit: float) -> None:
    if not np.isfinite(float(geom.home_height)):
        raise ConfigError(
            "invalid config:\n  geometry: rod_length is too short to reach the plate with the "
            "cranks horizontal; lengthen the rod or set geometry.home_height_mm"
        )
    home = jnp.zeros(6)
    margin = np.asarray(kinematics.ik_margin(geom, home))
    if not np.all(margin > 0):
        legs = ", ".join(
            f"leg {i + 1} margin {margin[i]:+.3f}" for i in np.flatnonzero(~(margin > 0))
        )
        raise ConfigError(
            f"invalid config:\n  geometry: the rods cannot reach the home pose ({legs})"
        )
    q_home = float(np.max(np.abs(np.asarray(kinematics.inverse_kinematics(geom, home)))))
    if q_home > angle_limit:
        raise ConfigError(
            f"invalid config:\n  servo.angle_limit_deg = {math.degrees(angle_limit):.3f}: the home "
            f"pose needs |λ| = {math.degrees(q_home):.3f} deg, past the limit"
        )


@functools.lru_cache(maxsize=32)
def model(config: Config) -> Model:
    """The dynamic `Model` of a config: its geometry and `inertia` and `friction` sections.

    Raises:
      ConfigError: as `geometry`; or the crank's inertia about its shaft is not above that of
        its mass at its COM (`hexjax.mjx.mjcf` and the MJX plant need the difference, its inertia
        about the COM, positive).
    """
    inertia, friction = config.inertia, config.friction
    _check_crank_inertia(inertia)
    plain = set(Model.__dataclass_fields__) & set(type(inertia).model_fields) - {"platform_inertia"}
    return Model(
        geometry=geometry(config),
        **_arrays(inertia, sorted(plain)),
        platform_inertia=jnp.diag(jnp.asarray(inertia.platform_inertia, dtype=float)),
        viscous_friction=jnp.asarray(friction.viscous, dtype=float),
        coulomb_friction=jnp.asarray(friction.coulomb, dtype=float),
        coulomb_speed=jnp.asarray(friction.coulomb_speed, dtype=float),
    )


def _check_crank_inertia(inertia) -> None:
    at_com = inertia.crank_mass * inertia.crank_com**2
    if not inertia.crank_inertia > at_com:
        raise ConfigError(
            f"invalid config:\n  inertia.crank_inertia_kg_m2 = {inertia.crank_inertia:g}: must "
            f"exceed crank_mass_kg × crank_com_mm² = {at_com:g} kg m² (the crank's inertia "
            "about its shaft includes its mass at its COM, parallel axes)"
        )


def plant_model(config: Config) -> Model:
    """The simulated plant's model: the plate mass × `platform_mass_scale`, plus the payload;
    the servo friction the controller does not know added to the config's.

    The controller keeps `model(config)`, the nominal one.
    """
    spec, nominal = config.simulation.plant, model(config)
    mass = nominal.platform_mass * spec.platform_mass_scale + spec.payload_mass
    return nominal.replace(
        platform_mass=mass,
        viscous_friction=nominal.viscous_friction + spec.viscous_friction,
        coulomb_friction=nominal.coulomb_friction + spec.coulomb_friction,
    )


def pose_limits(config: Config) -> PoseLimits:
    """The `PoseLimits` of a config: servo angle, joint cones, type II threshold and length."""
    joints = config.joints
    return PoseLimits(
        angle_limit=jnp.asarray(config.servo.angle_limit),
        cone_limit=jnp.asarray([joints.crank_cone_limit, joints.platform_cone_limit]),
        type2_threshold=jnp.asarray(config.singularity.type2_threshold),
        characteristic_length=jnp.asarray(config.characteristic_length),
    )


def motion_limits(config: Config) -> MotionLimits:
    """The `MotionLimits` of a config: its servo, joints, singularity and workspace sections."""
    servo = config.servo
    return MotionLimits(
        pose=pose_limits(config),
        box=jnp.asarray(config.workspace.bounds()),
        speed=jnp.asarray(servo.speed_limit),
        acceleration=jnp.asarray(servo.acceleration_limit),
        torque=jnp.asarray(servo.torque_limit),
    )


def scenario(config: Config) -> Scenario:
    """The closed loop's `Scenario`: the servo's torque limit, the `simulation` section and
    the servo lag and bias and the encoders' offsets (6,) of its `plant`, which never changes
    during the run."""
    servo = ("torque_lag", "torque_bias")
    plant = ("encoder_offset", "plant_change", *servo)
    names = [name for name in Scenario._fields if name not in ("torque_limit", *plant)]
    offset = jnp.asarray(config.simulation.plant.encoder_offset, dtype=float)
    return Scenario(
        torque_limit=jnp.asarray(config.servo.torque_limit, dtype=float),
        **_arrays(config.simulation, names),
        **_arrays(config.simulation.plant, servo),
        encoder_offset=jnp.broadcast_to(offset, (controllers.N_JOINTS,)),
        plant_change=plant_change.steady(),
    )


def mismatch_ranges(spec: PlantDistributionSpec) -> Mismatch:
    """The `Mismatch` ranges of a `tune.distribution` section, (2,) [low, high] a field, SI."""
    return Mismatch(**{name: jnp.asarray(getattr(spec, name), float) for name in Mismatch._fields})


def controller_params(spec: ControlSpec) -> Any:
    """The params pytree of the controller a `control` section names; each gain (6,).

    Returns:
      `SlidingModeParams` (smc), `AdaptivePDParams` (adaptive_pd) or `ASMCParams` (asmc).
    """

    def params(kind):
        per_joint = {
            name: jnp.broadcast_to(jnp.asarray(getattr(spec, name), float), (controllers.N_JOINTS,))
            for name in kind._fields
            if name != "lyapunov_weight"
        }
        if "lyapunov_weight" in kind._fields:
            per_joint["lyapunov_weight"] = jnp.asarray(spec.lyapunov_weight, float)
        return kind(**per_joint)

    sliding, adaptive = params(controllers.SlidingModeParams), params(controllers.AdaptivePDParams)
    return {
        "smc": sliding,
        "adaptive_pd": adaptive,
        "asmc": controllers.ASMCParams(sliding, adaptive),
    }[spec.controller]


def controller(config: Config) -> controllers.Controller:
    """The controller of `config.control` on the config's nominal model."""
    spec = config.control
    return controllers.make_controller(model(config), spec.controller, spec.switching)


def tuning_weights(config: Config) -> tuning.Weights:
    """The tuning loss's `Weights` of `config.tune`: the soft maximum's temperature and the
    weights and knee of its chattering and torque terms."""
    spec = config.tune
    return tuning.Weights(
        smooth_max=jnp.asarray(spec.smooth_max),
        chattering=jnp.asarray(spec.chattering_weight),
        torque=jnp.asarray(spec.torque_weight),
        chattering_margin=jnp.asarray(spec.chattering_margin),
    )


def tuning_constraint(config: Config) -> tuning.Constraint | None:
    """The chattering constraint of `tune.chattering_limit` and `constraint_penalty`; None
    without a limit (the loss then prices chattering by its hinge)."""
    spec = config.tune
    if spec.chattering_limit is None:
        return None
    limit, penalty = jnp.asarray(spec.chattering_limit), jnp.asarray(spec.constraint_penalty)
    return tuning.Constraint(limit, penalty)


def planner_settings(spec: PlannerSpec) -> PlannerSettings:
    """The `PlannerSettings` of a `planner` section: its values, and for MOPSO's
    hyperparameters those its `mopso` section sets, `mopso.Params`'s defaults for the rest."""
    fields = set(PlannerSettings._fields) - {"mopso", "weights", "interval", "increment"}
    return PlannerSettings(
        **{name: getattr(spec, name) for name in sorted(fields)},
        weights=tuple(spec.weights),
        interval=tuple(spec.interval),
        increment=tuple(spec.increment),
        mopso=Params(n_iterations=spec.n_iterations, **spec.mopso.model_dump(exclude_none=True)),
    )
