"""Configuration: YAML in, a validated, frozen `Config` out, SI units inside.

Every physical value in YAML carries its unit in its key: `crank_length_mm: 60` or
`crank_length_m: 0.06`, `angle_limit_deg: 80` or `angle_limit_rad: 1.4`. The loader converts
once, here, to SI; everything after it is SI. A bad value raises one `ConfigError` naming the
field (as written in the YAML), the value and what is allowed.
"""

import math
from pathlib import Path
from typing import Any, ClassVar, Literal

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
from hexjax.config.fitting import IdentifySpec, TuneSpec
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
    # MJX's implementation of the mjx plant: its JAX pipeline, or MuJoCo Warp (a GPU's, float32)
    mjx_impl: Literal["jax", "warp"] = "jax"
    # MuJoCo's integrator of the mjx plant (`hexjax.mjx.mjcf`): implicitfast leads the
    # continuous-time motion by about half a time step; RK4 does not, at 4× the work a step
    mjx_integrator: Literal["implicitfast", "RK4", "Euler"] = "implicitfast"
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
    # the band of the multi-sine's frequencies: k times the default runs the same path k× faster
    multisine_band: Interval = quantity("frequency", (0.1, 0.5))  # reference.MULTISINE_BAND
    disturbance_amplitude: float = quantity("torque", 0.0, ge=0)  # τ_d on every servo
    disturbance_period: float = quantity("time", 1.0, gt=0)
    encoder_resolution: float = quantity("angle", 0.0, ge=0)  # quantisation step; 0: ideal
    encoder_noise: float = quantity("angle", 0.0, ge=0)  # Gaussian σ on the angle
    speed_noise: float = quantity("angular_speed", 0.0, ge=0)  # Gaussian σ on the speed
    divergence_error: float = quantity("angle", math.radians(30), gt=0)  # |q_e| that ends a run

    @model_validator(mode="after")
    def _check(self) -> "SimulationSpec":
        lo, hi = self.multisine_band
        if not 0 < lo < hi:
            raise ValueError(f"multisine_band_Hz = [{lo:g}, {hi:g}]: must be 0 < lo < hi")
        nyquist = 0.5 / self.time_step  # the band binds only a multi-sine run
        if self.reference == "multisine" and hi >= nyquist:
            raise ValueError(
                f"multisine_band_Hz = [{lo:g}, {hi:g}] with reference multisine: must be "
                f"0 < lo < hi < {nyquist:g}, half the control rate"
            )
        return self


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
    # Bounds of each knot interval Δt_j; the lower one low enough that the servo's speed,
    # acceleration and torque limits, not 6 × it, set the fastest motion (configs/thesis.yaml).
    interval: Interval = quantity("time", (0.01, 1.0))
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
    # a few members (a gap fill of a few rays) costs a batch, not the repository. null: 8 on
    # a CPU, where a gradient costs a row the same from 4 rows a batch up (550-580 us) and a
    # device's last batch is padded to the full size: 67 rows on two devices in 2.30-2.41 s
    # (batches of 25: 2.86-3.00 s, 100 rows computed instead of 80); on a GPU each device's
    # whole share at once.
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
    # that it equals its row of a sweep by construction; the check, polish and pick after the
    # search run on the same lanes. null: 1 on a CPU, where each placeholder lane costs as
    # much swarm bookkeeping (and polish, and re-check) as a live problem; 8 on a GPU, whose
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
