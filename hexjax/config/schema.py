"""Configuration: YAML in, a validated, frozen `Config` out, SI units inside.

Every physical value in YAML carries its unit in its key: `crank_length_mm: 60` or
`crank_length_m: 0.06`, `angle_limit_deg: 80` or `angle_limit_rad: 1.4`. The loader converts
once, here, to SI; everything after it is SI. A bad value raises one `ConfigError` naming the
field (as written in the YAML), the value and what is allowed.
"""

import math
from pathlib import Path
from typing import Any, ClassVar, Literal, get_args

import numpy as np
import pydantic
import yaml
from pydantic import Field, model_validator

from hexjax.config.fields import (
    UNITS,
    Interval,
    NonNegative,
    NonNegativeJoints,
    Positive,
    PositiveJoints,
    Section,
    SignedJoints,
    error_message,
    quantity,
)
from hexjax.errors import ConfigError
from hexjax.files.yaml_loader import read_yaml


class GeometrySpec(Section):
    """Kinematic dimensions (SPEC §1). See `hexjax.mechanism.geometry` for the layout they
    define."""

    base_radius: float = quantity("length", gt=0)  # r_b, servo shaft circle
    platform_radius: float = quantity("length", gt=0)  # r_p, platform joint circle
    base_pair_angle: float = quantity("angle", ge=0, lt=2 * math.pi / 3)  # μ
    platform_pair_angle: float = quantity("angle", ge=0, lt=2 * math.pi / 3)  # ζ
    crank_length: float = quantity("length", gt=0)  # a
    rod_length: float = quantity("length", gt=0)  # s
    crank_plane_angle: float = quantity("angle", ge=-math.pi, le=math.pi)  # c, from radial
    # h0; null: the height at which every crank is horizontal at home.
    home_height: float | None = quantity("length", None, gt=0)
    branch: int = Field(1, description="IK assembly branch, +1 or -1")

    @model_validator(mode="after")
    def _check(self) -> "GeometrySpec":
        if self.branch not in (1, -1):
            raise ValueError(f"branch = {self.branch}: must be +1 or -1")
        return self


class InertiaSpec(Section):
    """Masses and inertias of the moving bodies (SPEC §3)."""

    platform_mass: float = quantity("mass", gt=0)
    platform_inertia: tuple[Positive, Positive, Positive] = quantity("inertia")  # body axes
    platform_com: tuple[float, float, float] = quantity("length", (0.0, 0.0, 0.0))  # body frame
    crank_mass: float = quantity("mass", ge=0)
    crank_com: float = quantity("length", ge=0)  # COM distance from the shaft along the arm
    crank_inertia: float = quantity("inertia", ge=0)  # arm about its shaft
    rotor_inertia: float = quantity("inertia", 0.0, ge=0)  # servo rotor, reflected to output
    rod_mass: float = quantity("mass", ge=0)  # uniform thin rod
    gravity: float = quantity("acceleration", 9.81, ge=0)  # along −z of the base frame


class FrictionSpec(Section):
    """Servo joint friction `F(q̇) = b q̇ + F_c tanh(q̇ / v_c)` (SPEC §3)."""

    viscous: float = quantity("damping", 0.0, ge=0)  # b
    coulomb: float = quantity("torque", 0.0, ge=0)  # F_c
    coulomb_speed: float = quantity("angular_speed", 0.01, gt=0)  # v_c smoothing speed


class ServoSpec(Section):
    """Limits of the servo at each crank."""

    model: str = "unnamed"
    angle_limit: float = quantity("angle", gt=0, le=math.pi)  # |λ| ≤ this, from horizontal
    speed_limit: float = quantity("angular_speed", gt=0)
    acceleration_limit: float = quantity("angular_acceleration", gt=0)
    torque_limit: float = quantity("torque", gt=0)


class JointSpec(Section):
    """Spherical joints: the largest deflection of the rod from each joint's housing axis."""

    crank_cone_limit: float = quantity("angle", gt=0, lt=math.pi / 2)  # crank-tip joints
    platform_cone_limit: float = quantity("angle", gt=0, lt=math.pi / 2)  # platform joints


class SingularitySpec(Section):
    """Singularity measures (hexjax.mechanism.singularity)."""

    # Homogenises rotation and translation in the type II measure; null: platform radius.
    characteristic_length: float | None = quantity("length", None, gt=0)
    type2_threshold: float = Field(0.05, ge=0, lt=1)  # least allowed type II measure


class WorkspaceSpec(Section):
    """The task-space box the platform must stay in (thesis Chapter 3.1)."""

    x: Interval = quantity("length")
    y: Interval = quantity("length")
    z: Interval = quantity("length")
    roll: Interval = quantity("angle")
    pitch: Interval = quantity("angle")
    yaw: Interval = quantity("angle")

    AXES: ClassVar[tuple[str, ...]] = ("x", "y", "z", "roll", "pitch", "yaw")

    @model_validator(mode="after")
    def _check(self) -> "WorkspaceSpec":
        for axis in self.AXES:
            lo, hi = getattr(self, axis)
            if not lo < 0 < hi:
                suffix, factor = next(iter(UNITS[self.unit_of(axis)].items()))
                raise ValueError(
                    f"{axis}_{suffix} = [{lo / factor:g}, {hi / factor:g}]: "
                    "must contain home, lo < 0 < hi"
                )
        return self

    def bounds(self) -> np.ndarray:
        """(6, 2) [lo, hi] of each pose coordinate, SI."""
        return np.array([getattr(self, axis) for axis in self.AXES])


class ControlSpec(Section):
    """Sliding-mode and adaptive sliding-mode controllers (SPEC §7, thesis Chapter 4).

    Defaults are the thesis's Table 5-4 where it gives them (α1, α2, K_p(0), K_d(0), ω, ξ, all
    × I); the switching gain K, surface slope Λ, boundary layer φ and Lyapunov weight Q are
    not in the extract and are our choices. The thesis's switching function is `sign`
    (Eq. 4-7); the default is `tanh`, because a sign term at 1 kHz makes the torque chatter and
    the thesis reports its ASMC torque smooth. A value is one for all joints or a list of six.
    """

    controller: Literal["asmc", "smc", "adaptive_pd"] = "asmc"
    switching: Literal["sign", "saturation", "tanh"] = "tanh"  # switch(s) of τ_SMC
    boundary_layer: PositiveJoints = quantity("rate", 0.05)  # φ of saturation / tanh, on s
    surface_slope: PositiveJoints = quantity("rate", 50.0)  # Λ in s = q̇_e + Λ q_e
    switching_gain: PositiveJoints = quantity("torque", 1.0)  # K
    kp_rate: NonNegativeJoints = 0.1  # α1 (Eq. 4-37)
    kd_rate: NonNegativeJoints = 0.01  # α2 (Eq. 4-37)
    kp_initial: NonNegativeJoints = quantity("stiffness", 5.0)  # K_p(0)
    kd_initial: NonNegativeJoints = quantity("damping", 0.005)  # K_d(0)
    natural_frequency: PositiveJoints = quantity("rate", 5.0)  # ω of the reference error model
    damping_ratio: PositiveJoints = 2.0  # ξ
    lyapunov_weight: float = Field(1.0, gt=0)  # Q = this × I (12 × 12) in P D + Dᵀ P = −Q


class PlantSpec(Section):
    """The simulated plant; the controller keeps the nominal model of the config."""

    kind: Literal["analytic", "mjx"] = "analytic"
    platform_mass_scale: float = Field(1.0, gt=0)  # plate mass × this in the plant only
    payload_mass: float = quantity("mass", 0.0, ge=0)  # unmodelled, at the plate COM
    # Servo effects the controller does not know: friction beyond the config's `friction`
    # (viscous b, Coulomb F_c), a first-order lag of the applied torque and a constant bias.
    viscous_friction: float = quantity("damping", 0.0, ge=0)
    coulomb_friction: float = quantity("torque", 0.0, ge=0)
    torque_lag: float = quantity("time", 0.0, ge=0, le=1.0)  # time constant; 0: none
    torque_bias: float = quantity("torque", 0.0)  # added to every servo's torque
    # what each encoder reads at a true crank angle of zero: its zero's error, one or six values
    encoder_offset: SignedJoints = quantity("angle", 0.0)


class SimulationSpec(Section):
    """Closed-loop runs (SPEC §7): RK4 at a fixed step, disturbance, sensors, divergence."""

    duration: float = quantity("time", 10.0, gt=0)
    time_step: float = quantity("time", 1e-3, gt=0)
    plant: PlantSpec = PlantSpec()
    # Desired path: "thesis" (the Chapter 5.2 test path), "multisine" (a six-axis multi-sine,
    # `hexjax.control.reference.multisine_path`) or a CSV of poses (t, x, …, yaw, SI).
    reference: str = "thesis"
    reference_scale: float = Field(1.0, gt=0)  # amplitude factor of the thesis or multi-sine
    multisine_seed: int = Field(0, ge=0)  # draws the multi-sine's frequencies and phases
    disturbance_amplitude: float = quantity("torque", 0.0, ge=0)  # τ_d on every servo
    disturbance_period: float = quantity("time", 1.0, gt=0)
    encoder_resolution: float = quantity("angle", 0.0, ge=0)  # quantisation step; 0: ideal
    encoder_noise: float = quantity("angle", 0.0, ge=0)  # Gaussian σ on the angle
    speed_noise: float = quantity("angular_speed", 0.0, ge=0)  # Gaussian σ on the speed
    divergence_error: float = quantity("angle", math.radians(30), gt=0)  # |q_e| that ends a run


class PoseSpec(Section):
    """A platform pose: offset from home and ZYX Euler angles (SPEC §1)."""

    x: float = quantity("length", 0.0)
    y: float = quantity("length", 0.0)
    z: float = quantity("length", 0.0)
    roll: float = quantity("angle", 0.0)  # γ
    pitch: float = quantity("angle", 0.0)  # β
    yaw: float = quantity("angle", 0.0)  # α

    def array(self) -> np.ndarray:
        """(6,) [x, y, z] m, [γ, β, α] rad."""
        return np.array([self.x, self.y, self.z, self.roll, self.pitch, self.yaw])


class MopsoSpec(Section):
    """MOPSO hyperparameters; null (the default) takes `hexjax.moo.mopso.Params`'s default, the
    thesis's Table 5-3."""

    w: float | None = Field(None, ge=0)  # inertia weight
    w_damp: float | None = Field(None, gt=0, le=1)  # inertia damping per iteration
    c1: float | None = Field(None, ge=0)  # cognitive coefficient
    c2: float | None = Field(None, ge=0)  # social coefficient
    n_grid: int | None = Field(None, ge=1)  # grid cells per objective
    alpha: float | None = Field(None, ge=0)  # grid inflation
    beta: float | None = Field(None, ge=0)  # leader selection pressure
    gamma: float | None = Field(None, ge=0)  # deletion selection pressure
    mu: float | None = Field(None, gt=0)  # mutation rate
    archive: Literal["grid", "crowding"] | None = None  # Coello's adaptive grid, or MOPSO-CD's
    leader_fraction: float | None = Field(None, gt=0, le=1)  # crowding: least crowded share


class PlannerSpec(Section):
    """The optimal path planner (SPEC §4–§5, thesis Chapter 3.2 and Tables 5-2, 5-3).

    Defaults: the thesis's test case, home to [−50, 50, −20 mm, −4, −6, −5°], with its
    swarm, repository and iteration counts.
    """

    start: PoseSpec = PoseSpec()  # P_0
    target: PoseSpec = PoseSpec(
        x_mm=-50, y_mm=50, z_mm=-20, roll_deg=-4, pitch_deg=-6, yaw_deg=-5
    )  # P_e
    interval: Interval = quantity("time", (0.05, 1.0))  # bounds of each knot interval Δt_j
    increment: Interval = (0.01, 1.0)  # bounds of each summation increment C_n (Eq. 3-13)
    # Bounded so that a typo is refused before any work: a billion particles took the machine's
    # memory; 2**31 iterations overflowed the swarm's int32 iteration count and hung.
    n_particles: int = Field(200, ge=2, le=1_000_000)  # nPop
    n_repository: int = Field(100, ge=1, le=10_000)  # nRep
    n_iterations: int = Field(200, ge=1, le=1_000_000)  # MaxIt
    n_samples: int = Field(1000, ge=2)  # samples per trajectory at full fidelity
    # The swarm's evaluation (SPEC §8.1): "low", Gauss–Legendre quadrature on the knot spans
    # (the final repository re-evaluated at n_samples), or "full", n_samples throughout.
    fidelity: Literal["low", "full"] = "low"
    quadrature_nodes: int = Field(4, ge=1, le=64)  # low fidelity: nodes per knot span
    # The swarm's float type. float32 is within 1e-3 of float64 on the objectives; a
    # thesis-size float32 search ran 1.3-1.5x faster on the 2-core CPU for a front of 99.3 %
    # of the hypervolume (docs/BENCHMARKS.md). The front's full-fidelity check, its polish
    # and the pick's re-check stay float64 either way.
    search_dtype: Literal["float64", "float32"] = "float64"
    # Gradient polish of the front after the swarm (SPEC §8.2, `hexjax.moo.polish`).
    polish: bool = True
    polish_steps: int = Field(40, ge=1)  # adam steps per front member
    polish_learning_rate: float = Field(0.03, gt=0)  # in decision units (intervals: s)
    # Then adam steps of every member together up the front's hypervolume (0: none). 40
    # lifted the polished front to 102.4 % of the best peer's hypervolume at equal cost (101.9
    # % without; README); off by default: on the 2-core CPU a thesis-size plan with them took
    # 92.3 s cold and 14.2-15.8 s warm, without 68.4 s and 13.1-13.9 s (the climb's program's
    # compilation, its steps).
    polish_hypervolume_steps: int = Field(0, ge=0)
    polish_hypervolume_learning_rate: float = Field(0.003, gt=0)  # in decision units
    polish_gap_fill: bool = True  # last, polish rays the front leaves uncovered, to capacity
    # Members a device polishes together (one vmap), batch after batch, so that a polish of
    # a few members (a gap fill of a few rays) costs a batch, not the repository. null: 25 on
    # a CPU (on two devices, 98 members in 0.96-1.01 s and 29 rays in 0.47-0.49 s; batches
    # of 16: 1.10-1.20 s and 0.29-0.31 s); on a GPU each device's whole share at once.
    polish_batch: int | None = Field(None, ge=1)
    # Candidates evaluated together (mopso.Problem.batch_size). null: on a CPU one at a time
    # at full fidelity (its intermediates stay in cache) and 4 by quadrature (a thesis-size
    # search 2.56-2.63 s against 3.37-3.63 s one at a time); the whole swarm on a GPU.
    evaluation_batch: int | None = Field(None, ge=1)
    check_step: float = quantity("time", 1e-3, gt=0)  # re-check step of the pick (Table 5-2)
    weights: tuple[NonNegative, NonNegative, NonNegative] = (1.0, 1.0, 1.0)  # pick (t, L, τ)
    checkpoint_every: int = Field(10, ge=1)  # iterations between MOPSO checkpoints
    # Problems in one batched MOPSO program: a sweep runs its problems this many at a time,
    # and a lone plan runs as such a batch too (the rest placeholders, never evaluated), so
    # that it equals its row of a sweep by construction. null: 1 on a CPU, where each
    # placeholder lane costs as much swarm bookkeeping as a live problem; 8 on a GPU, whose
    # lanes run side by side but whose evaluation batch spans every lane's swarm, live or not.
    batch_problems: int | None = Field(None, ge=1)
    mopso: MopsoSpec = MopsoSpec()

    @model_validator(mode="after")
    def _check(self) -> "PlannerSpec":
        for name in ("interval", "increment"):
            lo, hi = getattr(self, name)
            if not 0 < lo < hi:
                raise ValueError(f"{name} = [{lo:g}, {hi:g}]: must be 0 < lo < hi")
        if sum(self.weights) <= 0:
            raise ValueError(f"weights = {list(self.weights)}: need one > 0")
        return self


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
    0.4 N·m, 12- to 16-bit encoders with noise. Training scenario i follows the multi-sine of
    seed `training_paths[i % len]`, held-out plant i that of `held_out_paths[i % len]`; the two
    sets of paths must not meet, so no held-out plant runs a path the tuning saw.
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
    )
    # Each range's bounds, SI: (lowest low, highest high), None for unbounded.
    BOUNDS: ClassVar[dict[str, tuple[float | None, float | None]]] = {
        "platform_mass_scale": (1e-3, 1e3),
        "payload_mass": (0.0, None),
        "viscous_friction": (0.0, None),
        "coulomb_friction": (0.0, None),
        "torque_lag": (0.0, 1.0),
        "torque_bias": (None, None),
        "disturbance_amplitude": (0.0, None),
        "disturbance_period": (1e-3, None),
        "encoder_bits": (4.0, 32.0),
        "encoder_noise": (0.0, None),
        "speed_noise": (0.0, None),
    }

    @model_validator(mode="after")
    def _check(self) -> "PlantDistributionSpec":
        for name in self.RANGES:
            lo, hi = getattr(self, name)
            least, most = self.BOUNDS[name]
            unit = self.unit_of(name)
            suffix, factor = next(iter(UNITS[unit].items())) if unit else ("", 1.0)
            key = f"{name}_{suffix}" if suffix else name
            shown = f"{key} = [{lo / factor:g}, {hi / factor:g}]"
            if lo > hi:
                raise ValueError(f"{shown}: low must not exceed high")
            if (least is not None and lo < least) or (most is not None and hi > most):
                allowed = " and ".join(
                    f"{word} {bound / factor:g}"
                    for word, bound in (("≥", least), ("≤", most))
                    if bound is not None
                )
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
    learning_rate: float = Field(0.1, gt=0)  # adam's, on the log-parameters; cosine decay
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
                unit = self.unit_of(name)
                suffix, factor = next(iter(UNITS[unit].items())) if unit else ("", 1.0)
                key = f"{name}_{suffix}" if suffix else name
                raise ValueError(f"{key} = [{lo / factor:g}, {hi / factor:g}]: must be {rule}")
        return self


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
    windows: int = Field(40, ge=1, le=10_000)  # windows per recording, spread evenly
    iterations: int = Field(20, ge=1, le=1000)  # most Levenberg–Marquardt linearisations
    use_pose: bool = True  # fit the recorded pose too, where every recording has one
    # σ of the measurements, the residuals' divisors (the fit's σ̂ rescales the errors)
    angle_noise: float = quantity("angle", 2.5e-4, gt=0)
    position_noise: float = quantity("length", 1e-4, gt=0)
    orientation_noise: float = quantity("angle", 2.5e-4, gt=0)
    torque_lag_guess: float = quantity("time", 0.01, gt=0)  # the lag to start from
    # a parameter whose σ passes this fraction of its bounds' span is reported unidentified
    unidentified_spread: float = Field(0.1, gt=0, le=1)


class Config(Section):
    """A whole hexjax configuration, validated and frozen; SI inside.

    `hexjax.config.convert` turns it into the pytrees the library takes (and checks what needs
    the kinematics: that the rods reach the home pose within the servo's angle limit).
    """

    geometry: GeometrySpec
    inertia: InertiaSpec
    friction: FrictionSpec = FrictionSpec()
    servo: ServoSpec
    joints: JointSpec
    singularity: SingularitySpec = SingularitySpec()
    workspace: WorkspaceSpec
    control: ControlSpec = ControlSpec()
    simulation: SimulationSpec = SimulationSpec()
    planner: PlannerSpec = PlannerSpec()
    tune: TuneSpec = TuneSpec()
    identify: IdentifySpec = IdentifySpec()

    @property
    def characteristic_length(self) -> float:
        """Length, m, that homogenises rotations and translations (type II measure, path length)."""
        length = self.singularity.characteristic_length
        return self.geometry.platform_radius if length is None else length

    def dump(self, path: str | Path) -> None:
        """Write this config as YAML (mm, deg) that `load_config` reads back to the same values."""
        Path(path).write_text(yaml.safe_dump(self.to_yaml_dict(), sort_keys=False))


def parse_config(data: Any) -> Config:
    """Validate a config given as a dict (as read from YAML).

    Raises:
      ConfigError: naming each bad field, its value and what is allowed.
    """
    if not isinstance(data, dict):
        raise ConfigError(
            f"invalid config: expected a mapping at the top level, got {type(data).__name__}"
        )
    try:
        return Config.model_validate(data)
    except pydantic.ValidationError as err:
        raise ConfigError(error_message(err, Config)) from None


def load_config(path: str | Path) -> Config:
    """Read and validate a YAML config file.

    Raises:
      ConfigError: on unreadable YAML or any invalid field.
    """
    return parse_config(read_yaml(path))
