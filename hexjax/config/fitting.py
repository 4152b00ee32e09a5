"""The config sections of what hexjax fits to data: the controller's parameters (`tune`, with
the distribution of plants it may train and be judged on) and the plant's (`identify`).

Sections of `hexjax.config.schema.Config`, written and validated as the others are
(`hexjax.config.fields`): SI inside, units in the keys.
"""

import math
from typing import ClassVar, Literal, get_args

from pydantic import Field, model_validator

from hexjax.config.fields import Interval, Section, quantity

TunedName = Literal[
    "kp_rate",
    "kd_rate",
    "surface_slope",
    "switching_gain",
    "boundary_layer",
    "kp_initial",
    "kd_initial",
]  # the fields of `hexjax.control.tuning.TUNED`


class PlantDistributionSpec(Section):
    """Plants drawn for tuning and held-out evaluation (`hexjax.control.plant_distribution`).

    Each range is [low, high], drawn uniformly (encoder bits as whole numbers); the defaults
    span what a hobby or lab hexapod does: the plate 0.8 to 2.5 times as heavy with up to
    1.2 kg of payload, friction, lag and bias its servos may add, a disturbance of up to
    0.4 N·m, 12- to 16-bit encoders with noise; and half of the plants change during the run
    (`changing_fraction`), between a quarter and three quarters of it (`change_at`): the
    payload becomes another (up to 1.2 kg: one picked up or put down), the friction rises by
    up to as much again as the ranges above, over up to 0.5 s. Training scenario i follows the
    multi-sine of seed `training_paths[i % len]`, held-out plant i that of
    `held_out_paths[i % len]`; the two sets of paths must not meet, so no held-out plant runs a
    path the tuning saw.
    """

    # drawn once, beside the training cases (0: the held-out check alone)
    training_scenarios: int = Field(32, ge=0, le=4096)
    held_out_scenarios: int = Field(100, ge=0, le=4096)  # drawn from another key, plus corners
    seed: int = Field(0, ge=0, le=2**31 - 1)  # of the draws (held out: seed + 1)
    training_paths: tuple[int, ...] = Field((0, 2, 3, 4), min_length=1)  # multi-sine seeds
    held_out_paths: tuple[int, ...] = Field((1, 5, 6, 7), min_length=1)
    platform_mass_scale: Interval = (0.8, 2.5)
    payload_mass: Interval = quantity("mass", (0.0, 1.2))
    viscous_friction: Interval = quantity("damping", (0.0, 0.05))
    coulomb_friction: Interval = quantity("torque", (0.0, 0.1))
    torque_lag: Interval = quantity("time", (0.0, 0.005))
    torque_bias: Interval = quantity("torque", (-0.02, 0.02))
    disturbance_amplitude: Interval = quantity("torque", (0.0, 0.4))
    disturbance_period: Interval = quantity("time", (0.3, 2.0))
    encoder_bits: Interval = (12.0, 16.0)
    encoder_noise: Interval = quantity("angle", (0.0, math.radians(0.02)))
    speed_noise: Interval = quantity("angular_speed", (0.0, math.radians(1.0)))
    # the plants that change during the run (hexjax.control.plant_change); the others steady
    changing_fraction: float = Field(0.5, ge=0, le=1)
    change_at: Interval = (0.25, 0.75)  # when, a fraction of the run
    payload_mass_after: Interval = quantity("mass", (0.0, 1.2))  # the payload from then on
    viscous_friction_rise: Interval = quantity("damping", (0.0, 0.05))
    coulomb_friction_rise: Interval = quantity("torque", (0.0, 0.1))
    friction_ramp: Interval = quantity("time", (0.0, 0.5))  # the rise's length; 0 a step

    RANGES: ClassVar[tuple[str, ...]] = (
        "platform_mass_scale",
        "payload_mass",
        "viscous_friction",
        "coulomb_friction",
        "torque_lag",
        "torque_bias",
        "disturbance_amplitude",
        "disturbance_period",
        "encoder_bits",
        "encoder_noise",
        "speed_noise",
        "change_at",
        "payload_mass_after",
        "viscous_friction_rise",
        "coulomb_friction_rise",
        "friction_ramp",
    )
    BOUNDS: ClassVar[dict[str, tuple[float, float]]] = {
        "platform_mass_scale": (1e-3, 1e3),
        "payload_mass": (0.0, 1e3),
        "viscous_friction": (0.0, 1e3),
        "coulomb_friction": (0.0, 1e3),
        "torque_lag": (0.0, 1.0),
        "torque_bias": (-1e3, 1e3),
        "disturbance_amplitude": (0.0, 1e3),
        "disturbance_period": (1e-3, 1e3),
        "encoder_bits": (4.0, 32.0),
        "encoder_noise": (0.0, math.pi),
        "speed_noise": (0.0, 1e3),
        "change_at": (0.0, 1.0),
        "payload_mass_after": (0.0, 1e3),
        "viscous_friction_rise": (0.0, 1e3),
        "coulomb_friction_rise": (0.0, 1e3),
        "friction_ramp": (0.0, 1e3),
    }  # each range's bounds, SI: (lowest low, highest high)

    @model_validator(mode="after")
    def _check(self) -> "PlantDistributionSpec":
        for name in self.RANGES:
            lo, hi = getattr(self, name)
            least, most = self.BOUNDS[name]
            key, factor = self.display_key(name)
            shown = f"{key} = [{lo / factor:g}, {hi / factor:g}]"
            if lo > hi:
                raise ValueError(f"{shown}: low must not exceed high")
            if lo < least or hi > most:
                allowed = f"≥ {least / factor:g} and ≤ {most / factor:g}"
                raise ValueError(f"{shown}: each end must be {allowed}")
            if name == "encoder_bits" and (lo != int(lo) or hi != int(hi)):
                raise ValueError(f"{shown}: whole numbers of bits")
        shared = sorted(set(self.training_paths) & set(self.held_out_paths))
        if shared:
            raise ValueError(
                f"training_paths and held_out_paths share multi-sine seeds {shared}: "
                "a held-out plant must run a path the tuning never saw"
            )
        return self


class TuneSpec(Section):
    """Gradient tuning of the controller (`hexjax.control.tuning`, `hexjax tune`).

    `training` and `held_out` name case overlays (as `hexjax simulate --case` takes them, a
    file or a name in `configs/cases/`), each applied to this config; training runs last
    `duration` on the analytic plant with tanh switching, held-out ones as their case says.
    """

    steps: int = Field(20, ge=1)  # optimiser steps
    # adam's peak rate on the log-parameters (it moves each by at most about the rate a step);
    # the rate rises linearly from a tenth of the peak over the first `warmup_fraction` of the
    # steps, then cosine-decays back to a tenth (hexjax.control.tuning.schedule). The defaults
    # stop early, which holds better off the training set; 1.0, 0.15, 0.5 and 1e-3 reach a
    # lower training loss sooner (README, "peers") and chatter more on held-out plants
    learning_rate: float = Field(0.1, gt=0)
    warmup_fraction: float = Field(0.0, ge=0, lt=1)
    momentum: float = Field(0.9, ge=0, lt=1)  # adam's β1: it averages ~1 / (1 − β1) gradients
    # adam's ε: a parameter whose gradient is below it moves in proportion to the gradient, not
    # by the rate (so parameters the loss barely sees, as α1 and α2, stay put)
    epsilon: float = Field(1e-8, gt=0)
    clip_norm: float = Field(1.0, gt=0)  # clip_by_global_norm of the gradient
    duration: float = quantity("time", 2.0, gt=0)  # training horizon of every scenario
    smooth_max: float = Field(0.02, gt=0)  # temperature of the worst-axis RMSE's soft max
    chattering_weight: float = Field(10.0, ge=0)  # w_c of the hinge on chattering
    # its knee: a training scenario's chattering relative to its initial one (hexjax.control.tuning)
    chattering_margin: float = Field(1.0, gt=0)
    torque_weight: float = Field(10.0, ge=0)  # on torque commanded beyond the servo limit
    # chattering as a constraint: each training scenario's at most this × its initial one, held
    # by the augmented Lagrangian of penalty `constraint_penalty` (replacing the hinge); null: no
    chattering_limit: float | None = Field(None, gt=0)
    constraint_penalty: float = Field(10.0, gt=0)
    # the loss is the mean of this worst fraction of the training scenarios' shares (CVaR); 1: all
    tail_fraction: float = Field(1.0, gt=0, le=1)
    # plants drawn for training (beside the `training` cases) and for held-out evaluation
    distribution: PlantDistributionSpec | None = None
    # an ablation: tune again with α1, α2 (kp_rate, kd_rate) held at this config's values, on
    # the same batch, and judge both on the held-out plants that change (report.md)
    rates_ablation: bool = False
    per_joint: bool = False  # one value per joint, or one shared by the six
    # parameters held at this config's values (hexjax.control.tuning.TUNED's names)
    fixed: tuple[TunedName, ...] = ()
    gradient: Literal["reverse", "forward"] = "reverse"  # autodiff mode (see hexjax.control.tuning)
    checkpoint_chunk: int = Field(100, ge=1)  # reverse mode: steps per rematerialised chunk
    checkpoint_every: int = Field(5, ge=1)  # optimiser steps between checkpoints
    training: tuple[str, ...] = Field(
        (
            "tune/thesis",
            "tune/thesis-disturbed",
            "tune/thesis-encoders",
            "tune/multisine-heavy",
            "tune/multisine-friction",
        ),
        min_length=1,  # the loss is a mean over them
    )
    held_out: tuple[str, ...] = (
        "tune/held-heavy",
        "tune/held-disturbed",
        "tune/held-encoders",
        "tune/held-all",
        "tune/held-sign",
        "tune/held-mjx",
    )

    @model_validator(mode="after")
    def _check(self) -> "TuneSpec":
        if len(set(self.fixed)) == len(get_args(TunedName)):
            raise ValueError(f"fixed = {list(self.fixed)}: every parameter held, none to tune")
        if self.rates_ablation:
            drawn = self.distribution
            if drawn is None or drawn.held_out_scenarios == 0:
                raise ValueError(
                    "rates_ablation = true: it is judged on the held-out plants that change, "
                    "and needs a tune.distribution with held_out_scenarios ≥ 1"
                )
            if {"kp_rate", "kd_rate"} <= set(self.fixed):
                raise ValueError("rates_ablation = true: kp_rate and kd_rate are already fixed")
            if len(set(self.fixed) | {"kp_rate", "kd_rate"}) == len(get_args(TunedName)):
                raise ValueError(
                    f"rates_ablation = true with fixed = {list(self.fixed)}: nothing is left "
                    "to tune once the rates are held too"
                )
        return self


IdentifiedName = Literal[
    "platform_mass_scale",
    "platform_com",
    "platform_moments",
    "payload_mass",
    "payload_position",
    "crank_inertia_scale",
    "rod_mass_scale",
    "viscous_friction",
    "coulomb_friction",
    "torque_lag",
    "torque_bias",
    "encoder_offset",
]  # the fields of `hexjax.identification.parameters.PlantParameters`


class IdentifyBoundsSpec(Section):
    """The box of each fitted quantity, [lo, hi] (`hexjax identify`)."""

    platform_mass_scale: Interval = (0.2, 5.0)  # × the config's plate mass
    platform_com: Interval = quantity("length", (-0.1, 0.1))  # each axis, platform frame
    platform_moments: Interval = quantity("inertia", (1e-6, 1.0))  # Σ_ii, second moments
    payload_mass: Interval = quantity("mass", (0.0, 10.0))
    payload_position: Interval = quantity("length", (-0.3, 0.3))  # each axis, platform frame
    crank_inertia_scale: Interval = (0.6, 5.0)  # × the crank's (and rotor's) inertia
    rod_mass_scale: Interval = (0.25, 4.0)  # × the rod's mass
    viscous_friction: Interval = quantity("damping", (0.0, 2.0))
    coulomb_friction: Interval = quantity("torque", (0.0, 2.0))
    torque_lag: Interval = quantity("time", (1e-4, 0.2))
    torque_bias: Interval = quantity("torque", (-2.0, 2.0))
    encoder_offset: Interval = quantity("angle", (-math.radians(2), math.radians(2)))

    LOGARITHMIC: ClassVar[tuple[str, ...]] = (
        "platform_mass_scale",
        "platform_moments",
        "crank_inertia_scale",
        "rod_mass_scale",
        "torque_lag",
    )

    @model_validator(mode="after")
    def _check(self) -> "IdentifyBoundsSpec":
        for name in type(self).model_fields:
            lo, hi = getattr(self, name)
            positive = name in self.LOGARITHMIC  # fitted as a logarithm
            if not lo < hi or (positive and not lo > 0):
                rule = "0 < lo < hi" if positive else "lo < hi"
                key, factor = self.display_key(name)
                raise ValueError(f"{key} = [{lo / factor:g}, {hi / factor:g}]: must be {rule}")
        return self


class ExcitationSpec(Section):
    """The excitation motion `hexjax identify --design-excitation` designs
    (`hexjax.identification.excitation`): a quintic B-spline of `control_points` inner
    points a pose coordinate over `duration`, at rest at `planner.start` at both ends, within
    the planner's limits with `margin` of the servo's speed, acceleration and torque kept
    free, searched by MOPSO (`particles`, `iterations`) within ± `amplitude` of the workspace
    box's half-widths, for the most information of the fit this section sets up.
    """

    duration: float = quantity("time", 20.0, gt=0, le=600)  # as long as the recording
    control_points: int = Field(24, ge=1, le=200)  # inner control points a pose coordinate
    amplitude: float = Field(0.5, gt=0, le=1)  # of the box's half-widths, from the rest pose
    margin: float = Field(0.1, ge=0, lt=1)  # of the servo's speed, acceleration, torque
    particles: int = Field(16, ge=1, le=4096)  # MOPSO's swarm
    iterations: int = Field(10, ge=0, le=10_000)  # MOPSO's iterations (0: the first swarm)


class IdentifySpec(Section):
    """Identification of the plant from recordings (`hexjax identify`, `hexjax.identification`).

    The fit replays each recording in `windows` windows of `window` s, each from its own
    fitted initial state (multiple shooting), by Levenberg–Marquardt.
    """

    fit: tuple[IdentifiedName, ...] = (
        "platform_mass_scale",
        "viscous_friction",
        "coulomb_friction",
        "torque_lag",
        "torque_bias",
        "encoder_offset",
    )
    per_joint_friction: bool = False  # a friction per servo, or one shared by the six
    bounds: IdentifyBoundsSpec = IdentifyBoundsSpec()
    window: float = quantity("time", 0.05, gt=0)  # each shooting window's length
    # the held-out check's horizon: a held-out recording predicted in `windows` windows of this
    # length, each from its own fitted start, the parameters held (longer than `window`: what a
    # model mispredicts grows with the horizon, so that a start cannot absorb it)
    held_out_window: float = quantity("time", 0.1, gt=0)
    windows: int = Field(40, ge=1, le=10_000)  # windows per recording, spread evenly
    iterations: int = Field(20, ge=1, le=1000)  # most Levenberg–Marquardt linearisations
    # most instrumental-variable steps after them, where every recording has its reference
    # (x_des … yaw_des): the estimator for closed-loop recordings; 0 for least squares alone
    instrumental_steps: int = Field(10, ge=0, le=1000)
    use_pose: bool = True  # fit the recorded pose too, where every recording has one
    # σ of the measurements, the residuals' divisors (the fit's σ̂ rescales the errors)
    angle_noise: float = quantity("angle", 2.5e-4, gt=0)
    position_noise: float = quantity("length", 1e-4, gt=0)
    orientation_noise: float = quantity("angle", 2.5e-4, gt=0)
    torque_lag_guess: float = quantity("time", 0.01, gt=0)  # the lag to start from
    # a parameter whose σ passes this fraction of its bounds' span, or a non-negative one's
    # (friction, payload mass) of its value, is reported unidentified (`fit.determined`)
    unidentified_spread: float = Field(0.1, gt=0, le=1)
    excitation: ExcitationSpec = ExcitationSpec()  # `hexjax identify --design-excitation`
