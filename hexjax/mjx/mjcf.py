"""MJCF model of the hexapod from its dynamic `Model` (SPEC §6): an independent plant.

Per leg i (1-based names): body `crank{i}` on a hinge `crank{i}` at the shaft centre `A_i`,
axis `crank_axes(geom)[i]`, driven by the motor `servo{i}`; body `rod{i}` on a ball joint
`tip{i}` at the crank tip `D_i`; the plate `plate` is a free body; each loop is closed by an
equality `connect` of the rod's far end to the platform joint `B_i`. Contacts are off (every
geom is visual).

The bodies are defined in the home configuration, and each hinge's `ref` is its home crank
angle, so the model's reference configuration `qpos0` is the home pose at rest and a hinge's
`qpos` is the crank angle λ_i of SPEC §1 itself.

Inertias match `hexjax.mechanism.dynamics` exactly:
- plate: mass, COM offset and body-axis inertia of the config;
- crank: mass at `crank_com` along the arm; isotropic inertia about the COM of
  `crank_inertia − crank_mass·crank_com²`, so its inertia about the shaft is `crank_inertia`
  (only that component matters for a body turning on a fixed axis); the rotor inertia is the
  hinge `armature`;
- rod: uniform thin rod, `m s²/12` about its midpoint across its axis. A thin rod has no
  inertia about its own axis, which MuJoCo cannot take; it gets `ROD_AXIAL_INERTIA_RATIO`
  times its transverse inertia. Spin of a rod about its axis is a degree of freedom of this
  model that the analytic model has not; nothing torques it (frictionless ball joints, all
  forces through the axis), so its momentum stays zero from rest and it has no effect on the
  mechanism beyond conditioning.
- friction: viscous `b` as hinge `damping`; Coulomb `F_c` as hinge `frictionloss`, MuJoCo's
  dry friction (a constraint, not the analytic model's tanh smoothing), as stiff as the loop
  closure (`FRICTION_SOLREF`; MuJoCo's default of 20 ms lets a crank creep under its friction).

Integrator: `implicitfast` by default (MuJoCo's semi-implicit Euler with implicit damping); at
1 ms it leads the continuous-time motion by about half a step. `RK4` matches the analytic
plant's own RK4 to round-off where no dry friction acts, at four dynamics evaluations a step.
"""

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import NamedTuple

import numpy as np

from hexjax.mechanism.dynamics import Model
from hexjax.mechanism.geometry import N_LEGS, base_joints, crank_axes, platform_joints_local
from hexjax.mechanism.kinematics import crank_tips, inverse_kinematics, platform_joints

__all__ = [
    "FRICTION_SOLREF",
    "LOOP_SOLIMP",
    "LOOP_SOLREF",
    "MODEL_NAME",
    "ROD_AXIAL_INERTIA_RATIO",
    "build",
    "write",
]

MODEL_NAME = "hexapod"
# Inertia of a rod about its own axis, as a fraction of its transverse inertia.
ROD_AXIAL_INERTIA_RATIO = 1e-3
# Stiff loop closure: time constant 2 ms (2 steps at 1 ms), critical damping; impedance
# 0.999 → 0.9999 over 1 mm. Measured with the default config at 1 ms: 0.4 µm loop violation
# holding at home, ≤ 8 µm in a 1 Hz sway of 10 mm and 3°; impedance 0.99 leaves 10× more.
LOOP_SOLREF = (0.002, 1.0)
LOOP_SOLIMP = (0.999, 0.9999, 0.001)
# Dry friction's constraint (the hinges' `solreffriction`): the loop closure's time constant.
# A crank driven by 5 and 13 Hz torques for 0.1 s from home, RK4 at 1 ms: 0.0058° RMS from the
# analytic plant (tanh friction, v_c = 0.01 rad/s) against 0.0248° at MuJoCo's default 20 ms.
FRICTION_SOLREF = (0.002, 1.0)
# Size of the visual geoms, relative to the crank length.
_VISUAL_RADIUS = 0.06


def _fmt(*values) -> str:
    """Space-separated numbers, each the shortest text that reads back to the same double."""
    return " ".join(repr(float(v)) for v in np.ravel(values))


def _sub(parent: ET.Element, tag: str, **attrs) -> ET.Element:
    return ET.SubElement(parent, tag, {k: str(v) for k, v in attrs.items()})


class _Home(NamedTuple):
    """The mechanism at home, numpy, base frame, m: where the bodies are defined."""

    crank_angles: np.ndarray  # (6,) λ_i, rad
    shafts: np.ndarray  # (6, 3) A_i
    tips: np.ndarray  # (6, 3) D_i
    platform_joints: np.ndarray  # (6, 3) B_i
    axes: np.ndarray  # (6, 3) unit shaft axes


def _home(model: Model) -> _Home:
    geom = model.geometry
    q = inverse_kinematics(geom, np.zeros(6))
    return _Home(
        *(np.asarray(x) for x in (q, base_joints(geom), crank_tips(geom, q))),
        np.asarray(platform_joints(geom, np.zeros(6))),
        np.asarray(crank_axes(geom)),
    )


def _crank_inertia_about_com(model: Model) -> float:
    """Isotropic inertia, kg·m², of a crank about its COM that gives `crank_inertia` about
    its shaft (parallel axes).

    Raises:
      ValueError: where the crank's inertia about its shaft is below that of its mass at its COM.
    """
    at_com = float(model.crank_mass * model.crank_com**2)
    inertia = float(model.crank_inertia) - at_com
    if inertia <= 0:
        raise ValueError(
            f"inertia.crank_inertia = {float(model.crank_inertia):g} kg m² must exceed "
            f"crank_mass·crank_com² = {at_com:g} kg m²"
        )
    return inertia


def _options(root: ET.Element, model: Model, timestep: float, integrator: str, solver: str):
    _sub(root, "compiler", angle="radian", inertiafromgeom="false", autolimits="true")
    gravity = _fmt(0.0, 0.0, -model.gravity)
    _sub(
        root,
        "option",
        timestep=_fmt(timestep),
        gravity=gravity,
        integrator=integrator,
        solver=solver,
    )
    default = _sub(root, "default")
    _sub(default, "geom", contype=0, conaffinity=0, group=1, rgba="0.7 0.7 0.75 1")
    _sub(default, "joint", solreffriction=_fmt(*FRICTION_SOLREF))
    _sub(default, "equality", solref=_fmt(*LOOP_SOLREF), solimp=_fmt(*LOOP_SOLIMP))


def _base(world: ET.Element, model: Model, radius: float) -> None:
    geom = model.geometry
    _sub(world, "light", pos=_fmt(0, 0, 3 * geom.rod_length), dir="0 0 -1")
    size = _fmt(1.2 * float(geom.base_radius), radius / 2)
    _sub(
        world,
        "geom",
        name="base",
        type="cylinder",
        size=size,
        pos=_fmt(0, 0, -radius),
        rgba="0.3 0.3 0.35 1",
    )


def _leg(world: ET.Element, model: Model, home: _Home, i: int, radius: float) -> None:
    """Crank i (its hinge, mass and arm) and its rod (ball joint, thin-rod inertia)."""
    leg, a, s = i + 1, float(model.geometry.crank_length), float(model.geometry.rod_length)
    arm = home.tips[i] - home.shafts[i]
    crank = _sub(world, "body", name=f"crank{leg}", pos=_fmt(home.shafts[i]))
    _sub(
        crank,
        "joint",
        name=f"crank{leg}",
        type="hinge",
        axis=_fmt(home.axes[i]),
        ref=_fmt(home.crank_angles[i]),
        armature=_fmt(model.rotor_inertia),
        damping=_fmt(model.viscous_friction),
        frictionloss=_fmt(model.coulomb_friction),
    )
    com_inertia = _crank_inertia_about_com(model)
    _sub(
        crank,
        "inertial",
        pos=_fmt(float(model.crank_com) / a * arm),
        mass=_fmt(model.crank_mass),
        diaginertia=_fmt(*[com_inertia] * 3),
    )
    _sub(crank, "geom", type="capsule", fromto=_fmt(np.zeros(3), arm), size=_fmt(radius))
    direction = (home.platform_joints[i] - home.tips[i]) / s
    rod = _sub(crank, "body", name=f"rod{leg}", pos=_fmt(arm), zaxis=_fmt(direction))
    _sub(rod, "joint", name=f"tip{leg}", type="ball")
    transverse = float(model.rod_mass) * s**2 / 12
    inertia = (transverse, transverse, ROD_AXIAL_INERTIA_RATIO * transverse)
    _sub(
        rod,
        "inertial",
        pos=_fmt(0, 0, s / 2),
        mass=_fmt(model.rod_mass),
        diaginertia=_fmt(*inertia),
    )
    _sub(
        rod,
        "geom",
        type="capsule",
        fromto=_fmt(0, 0, 0, 0, 0, s),
        size=_fmt(radius / 2),
        rgba="0.8 0.5 0.2 1",
    )


def _plate(world: ET.Element, model: Model, radius: float) -> None:
    """The plate: a free body at home with its mass properties, its six joints drawn."""
    geom = model.geometry
    plate = _sub(world, "body", name="plate", pos=_fmt(0, 0, geom.home_height))
    _sub(plate, "freejoint", name="plate")
    _sub(
        plate,
        "inertial",
        pos=_fmt(model.platform_com),
        mass=_fmt(model.platform_mass),
        diaginertia=_fmt(np.diag(np.asarray(model.platform_inertia))),
    )
    size = _fmt(float(geom.platform_radius), radius / 2)
    _sub(plate, "geom", type="cylinder", size=size, rgba="0.2 0.5 0.8 0.8")
    for i, joint in enumerate(np.asarray(platform_joints_local(geom))):
        _sub(
            plate,
            "geom",
            name=f"platform_joint{i + 1}",
            type="sphere",
            pos=_fmt(joint),
            size=_fmt(radius),
        )


def _loop_closures(root: ET.Element, rod_length: float) -> None:
    equality = _sub(root, "equality")
    for leg in range(1, N_LEGS + 1):
        _sub(
            equality,
            "connect",
            name=f"loop{leg}",
            body1=f"rod{leg}",
            body2="plate",
            anchor=_fmt(0, 0, rod_length),
        )


def _motors(root: ET.Element, torque_limit: float) -> None:
    actuator = _sub(root, "actuator")
    for leg in range(1, N_LEGS + 1):
        _sub(
            actuator,
            "motor",
            name=f"servo{leg}",
            joint=f"crank{leg}",
            gear="1",
            ctrlrange=_fmt(-torque_limit, torque_limit),
        )


def build(
    model: Model,
    torque_limit: float,
    *,
    timestep: float = 1e-3,
    integrator: str = "implicitfast",
    solver: str = "Newton",
) -> str:
    """MJCF text of the hexapod of `model`, at home and at rest in its reference configuration.

    Args:
      model: dynamic model (geometry, inertia, friction).
      torque_limit: servo torque limit, N·m: the motors' control range.
      timestep: MuJoCo time step, s.
      integrator: MuJoCo integrator (`Euler`, `RK4`, `implicit`, `implicitfast`).
      solver: MuJoCo constraint solver (`Newton`, `CG`, `PGS`).

    Returns:
      MJCF XML.

    Raises:
      ValueError: where the crank's inertia about its shaft is below that of its mass at its COM.
    """
    radius = _VISUAL_RADIUS * float(model.geometry.crank_length)
    home = _home(model)
    root = ET.Element("mujoco", model=MODEL_NAME)
    _options(root, model, timestep, integrator, solver)
    world = _sub(root, "worldbody")
    _base(world, model, radius)
    for i in range(N_LEGS):
        _leg(world, model, home, i, radius)
    _plate(world, model, radius)
    _loop_closures(root, float(model.geometry.rod_length))
    _motors(root, float(torque_limit))
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"


def write(model: Model, torque_limit: float, out_dir: str | Path, **options) -> Path:
    """Write `build(model, torque_limit, **options)` to `out_dir/hexapod.xml` (directories
    made as needed).

    Returns:
      the path written.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"{MODEL_NAME}.xml"
    path.write_text(build(model, torque_limit, **options))
    return path
