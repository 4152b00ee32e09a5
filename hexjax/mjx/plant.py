"""The MuJoCo model of `hexjax.mjx.mjcf` as a JAX plant through MJX (SPEC §6).

`make_hexapod(model, torque_limit)` compiles the MJCF and puts it on the device;
`step(hexapod, data, tau)` is a pure function that sits in `lax.scan` and vmaps over `data`
and `tau`; `plate_pose` reads the plate as a 6-DOF body sensor would (SPEC §1: offset from
home, ZYX angles); `crank_state` reads the servo encoders; `qpos_at_pose` places the
mechanism at any reachable pose, and `qvel_at` moving through it; `closed_loop_plant` is the
`hexjax.control.closed_loop.Plant` of it.

Solver. MJX's default Newton solver batches a Cholesky factorisation; with some jax versions a
vmapped Newton step froze on a 2-core CPU (both XLA threads waiting in the batched LAPACK
call). The plant defaults to the conjugate-gradient solver, which factors nothing. Reverse-mode
`jax.grad` through `mjx.step` needs `iterations = 1` (the solver loop is a `while_loop`);
forward-mode (`jax.jvp`, `jax.jacfwd`) works with any count.

Implementations. `impl="jax"` (the default) is MJX's JAX pipeline, in the caller's precision;
`impl="warp"` is MuJoCo Warp through MJX (NVIDIA Warp kernels, float32 only, a GPU's; it needs
the `warp-lang` wheel MJX pins, `pip install "mujoco-mjx[warp]"`). Its state stays float32
inside the loop; `plate_pose` and `crank_state` read it as float32, and `closed_loop_plant`'s
readings are cast to the loop's precision.

The plant reads `qpos`/`qvel`, never `xpos`/`xmat`: after a step those still hold the
kinematics of the state before it. MJX relies on NumPy rank promotion, so its calls here run
with `jax.numpy_rank_promotion("allow")` whatever the caller's setting.
"""

import dataclasses

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from hexjax.control.closed_loop import Plant, PlantReading
from hexjax.mechanism.dynamics import Model
from hexjax.mechanism.geometry import N_LEGS, Geometry, crank_axes
from hexjax.mechanism.kinematics import (
    crank_tips,
    ik_margin,
    inverse_kinematics,
    platform_joints,
    platform_position,
)
from hexjax.mechanism.rotations import matrix_to_euler_zyx
from hexjax.mjx import mjcf
from hexjax.mjx.mujoco_mjx import mjx, require_warp

__all__ = [
    "MjxHexapod",
    "closed_loop_plant",
    "crank_state",
    "init_data",
    "loop_violation",
    "make_hexapod",
    "plate_pose",
    "qpos_at_pose",
    "qvel_at",
    "step",
]

_STATIC = dict(static=True)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class MjxHexapod:
    """MJX model of the hexapod with the addresses its readers need.

    A pytree: `model` and `geometry` are children, the rest static, so an `MjxHexapod` can be an
    argument of jitted and vmapped functions (`in_axes=None`).

    Attributes:
      model: the MJX model.
      geometry: the geometry the model was built from.
      rod_home_frames: (6, 3, 3) rod body orientations at home, base frame.
      mj_model: the MuJoCo model (CPU), static.
      crank_qpos: (6,) qpos address of each hinge (= crank angle λ_i, rad), static.
      crank_dof: (6,) qvel address of each hinge, static.
      tip_qpos: (6,) qpos address of each rod's ball-joint quaternion, static.
      plate_qpos: qpos address of the plate's free joint [position (3), quaternion (4)], static.
      impl: MJX's implementation, "jax" or "warp" (module docstring), static.
    """

    model: mjx.Model
    geometry: Geometry
    rod_home_frames: jax.Array
    mj_model: mujoco.MjModel = dataclasses.field(metadata=_STATIC)
    crank_qpos: tuple[int, ...] = dataclasses.field(metadata=_STATIC)
    crank_dof: tuple[int, ...] = dataclasses.field(metadata=_STATIC)
    tip_qpos: tuple[int, ...] = dataclasses.field(metadata=_STATIC)
    plate_qpos: int = dataclasses.field(metadata=_STATIC)
    impl: str = dataclasses.field(default="jax", metadata=_STATIC)


# The solver's tolerance by default: what float64 reaches, and float32 (MuJoCo Warp).
_TOLERANCE = {"jax": 1e-10, "warp": 1e-6}


def make_hexapod(
    model: Model,
    torque_limit: float,
    *,
    solver: mujoco.mjtSolver = mujoco.mjtSolver.mjSOL_CG,
    iterations: int = 100,
    ls_iterations: int = 50,
    tolerance: float | None = None,
    impl: str = "jax",
    **mjcf_options,
) -> MjxHexapod:
    """Compile `hexjax.mjx.mjcf.build(model, torque_limit)` and put it on the JAX device.

    Args:
      model: dynamic model (a mismatched plant: `model.replace(...)`).
      torque_limit: servo torque limit, N·m.
      solver: constraint solver (CG by default: see the module docstring).
      iterations: solver iteration cap.
      ls_iterations: line-search iteration cap.
      tolerance: solver tolerance (None: 1e-10 on the JAX pipeline, 1e-6 on Warp's float32).
      impl: MJX's implementation, "jax" or "warp" (module docstring).
      **mjcf_options: passed to `hexjax.mjx.mjcf.build` (timestep, integrator).

    Returns:
      the `MjxHexapod`; its `mj_model` carries the same solver options, for CPU comparisons.

    Raises:
      ValueError: ``impl`` is neither.
      InputError: ``impl`` is "warp" and NVIDIA Warp is not installed.
    """
    if impl not in _TOLERANCE:
        raise ValueError(f"impl = {impl!r}: MJX's implementation is one of {sorted(_TOLERANCE)}")
    if impl == "warp":
        require_warp()
    mj_model = mujoco.MjModel.from_xml_string(mjcf.build(model, torque_limit, **mjcf_options))
    mj_model.opt.solver = solver
    mj_model.opt.iterations = iterations
    mj_model.opt.ls_iterations = ls_iterations
    mj_model.opt.tolerance = _TOLERANCE[impl] if tolerance is None else tolerance

    def addresses(prefix: str, table: np.ndarray) -> tuple[int, ...]:
        ids = [mj_model.joint(f"{prefix}{leg}").id for leg in range(1, N_LEGS + 1)]
        return tuple(int(table[j]) for j in ids)

    mj_data = mujoco.MjData(mj_model)
    mujoco.mj_kinematics(mj_model, mj_data)
    rod_frames = np.stack(
        [mj_data.body(f"rod{leg}").xmat.reshape(3, 3) for leg in range(1, N_LEGS + 1)]
    )
    return MjxHexapod(
        model=mjx.put_model(mj_model, impl=impl),
        geometry=model.geometry,
        rod_home_frames=jnp.asarray(rod_frames),
        mj_model=mj_model,
        crank_qpos=addresses("crank", mj_model.jnt_qposadr),
        crank_dof=addresses("crank", mj_model.jnt_dofadr),
        tip_qpos=addresses("tip", mj_model.jnt_qposadr),
        plate_qpos=int(mj_model.jnt_qposadr[mj_model.joint("plate").id]),
        impl=impl,
    )


def _quat_from_axis_angle(axis: jax.Array, angle: jax.Array) -> jax.Array:
    """(4,) unit quaternion [w, x, y, z] of a turn by `angle` rad about unit `axis` (3,)."""
    return jnp.concatenate([jnp.cos(angle / 2)[None], jnp.sin(angle / 2) * axis])


def _quat_to_matrix(quat: jax.Array) -> jax.Array:
    """(3, 3) rotation matrix of a quaternion [w, x, y, z] (4,), normalised here."""
    w, x, y, z = quat / jnp.linalg.norm(quat)
    return jnp.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _quat_multiply(p: jax.Array, q: jax.Array) -> jax.Array:
    """(4,) Hamilton product p ⊗ q of quaternions [w, x, y, z]."""
    pw, pv, qw, qv = p[0], p[1:], q[0], q[1:]
    return jnp.concatenate([(pw * qw - pv @ qv)[None], pw * qv + qw * pv + jnp.cross(pv, qv)])


def _quat_from_euler_zyx(angles: jax.Array) -> jax.Array:
    """(4,) quaternion of `Rz(α) Ry(β) Rx(γ)` for angles [γ, β, α] (3,) rad."""
    unit = jnp.eye(3, dtype=angles.dtype)
    roll, pitch, yaw = (_quat_from_axis_angle(unit[k], angles[k]) for k in range(3))
    return _quat_multiply(yaw, _quat_multiply(pitch, roll))


def _quat_from_z(direction: jax.Array) -> jax.Array:
    """(4,) the least rotation taking the z axis to unit `direction` (3,) (not −z)."""
    quat = jnp.stack([1 + direction[2], -direction[1], direction[0], jnp.zeros_like(direction[0])])
    return quat / jnp.linalg.norm(quat)


def _rotation_about(axis: jax.Array, angle: jax.Array) -> jax.Array:
    """(3, 3) rotation by `angle` rad about unit `axis` (3,) (Rodrigues)."""
    return _quat_to_matrix(_quat_from_axis_angle(axis, angle))


def qpos_at_pose(hexapod: MjxHexapod, pose: jax.Array) -> jax.Array:
    """Generalized coordinates that place the plate at `pose` with every loop closed.

    Hinges at the IK crank angles; each rod turned from its home orientation by the least
    rotation that points it from its crank tip to its platform joint (no spin about its axis).

    Args:
      hexapod: the hexapod.
      pose: (6,) reachable pose, SI (check `hexjax.mechanism.kinematics.ik_margin`).

    Returns:
      (nq,) qpos.
    """
    geom = hexapod.geometry
    q = inverse_kinematics(geom, pose)
    q_home = inverse_kinematics(geom, jnp.zeros_like(pose))
    rods = platform_joints(geom, pose) - crank_tips(geom, q)
    rods = rods / jnp.linalg.norm(rods, axis=-1, keepdims=True)
    axes = crank_axes(geom)
    qpos = jnp.asarray(hexapod.mj_model.qpos0, dtype=pose.dtype)
    qpos = qpos.at[np.array(hexapod.crank_qpos)].set(q)
    for i, address in enumerate(hexapod.tip_qpos):
        # Rod frame with its ball joint at identity: the crank's turn from home, then home frame.
        frame = _rotation_about(axes[i], q[i] - q_home[i]) @ hexapod.rod_home_frames[i]
        qpos = qpos.at[address : address + 4].set(_quat_from_z(frame.T @ rods[i]))
    plate = jnp.concatenate([platform_position(geom, pose), _quat_from_euler_zyx(pose[3:])])
    return qpos.at[hexapod.plate_qpos : hexapod.plate_qpos + 7].set(plate)


def init_data(hexapod: MjxHexapod, pose: jax.Array | None = None) -> mjx.Data:
    """MJX data at rest at `pose` (6,) (home if None), kinematics computed.

    Args:
      hexapod: the hexapod.
      pose: (6,) reachable pose, SI.

    Returns:
      `mjx.Data`; vmap over `pose` for a batch.
    """
    # Warp allocates its data from the MuJoCo model; the JAX pipeline from the MJX one.
    source = hexapod.mj_model if hexapod.impl == "warp" else hexapod.model
    data = mjx.make_data(source, impl=hexapod.impl)
    if pose is not None:
        data = data.replace(qpos=qpos_at_pose(hexapod, jnp.asarray(pose)).astype(data.qpos.dtype))
    with jax.numpy_rank_promotion("allow"):
        return mjx.forward(hexapod.model, data)


def step(hexapod: MjxHexapod, data: mjx.Data, tau: jax.Array) -> mjx.Data:
    """The MJX state one MuJoCo time step later under crank torques `tau` (6,) N·m.

    Torques beyond the servo's torque limit are clipped by the actuators' control range.
    Pure, for `lax.scan`; vmap with `in_axes=(None, 0, 0)`.
    """
    with jax.numpy_rank_promotion("allow"):
        return mjx.step(hexapod.model, data.replace(ctrl=tau.astype(data.ctrl.dtype)))


def plate_pose(hexapod: MjxHexapod, data: mjx.Data) -> jax.Array:
    """(6,) plate pose as a 6-DOF sensor reads it: offset from home [x, y, z] m, ZYX angles rad."""
    free = data.qpos[hexapod.plate_qpos : hexapod.plate_qpos + 7]
    home = platform_position(hexapod.geometry, jnp.zeros(6, free.dtype))
    return jnp.concatenate([free[:3] - home, matrix_to_euler_zyx(_quat_to_matrix(free[3:]))])


def crank_state(hexapod: MjxHexapod, data: mjx.Data) -> tuple[jax.Array, jax.Array]:
    """Crank angles (6,) rad and speeds (6,) rad/s, as the servo encoders read them."""
    return data.qpos[np.array(hexapod.crank_qpos)], data.qvel[np.array(hexapod.crank_dof)]


def loop_violation(hexapod: MjxHexapod, data: mjx.Data) -> jax.Array:
    """(6,) distance, m, between each rod's far end and its platform joint, at `data.qpos`."""
    model = hexapod.model
    with jax.numpy_rank_promotion("allow"):
        data = mjx.kinematics(model, data)
    rods = np.asarray(hexapod.mj_model.eq_obj1id)
    plate = np.asarray(hexapod.mj_model.eq_obj2id)
    anchors = model.eq_data[:, :6]

    def world(body, anchor):
        return data.xpos[body] + data.xmat[body] @ anchor

    ends = jax.vmap(world)(rods, anchors[:, :3])
    joints = jax.vmap(world)(plate, anchors[:, 3:])
    return jnp.linalg.norm(ends - joints, axis=-1)


def _quat_rate_to_local_omega(quat: jax.Array, quat_dot: jax.Array) -> jax.Array:
    """(3,) angular velocity in the rotated frame, `2 vec(q* ⊗ q̇)`, of a unit quaternion (4,)."""
    w, v, w_dot, v_dot = quat[0], quat[1:], quat_dot[0], quat_dot[1:]
    return 2 * (w * v_dot - w_dot * v - jnp.cross(v, v_dot))


def qvel_at(hexapod: MjxHexapod, pose: jax.Array, pose_dot: jax.Array) -> jax.Array:
    """(nv,) generalized velocity of the mechanism moving through `pose` at `pose_dot` (6,).

    The time derivative of `qpos_at_pose` (forward mode), mapped to MuJoCo's
    velocities: hinge rates as they are, free-joint linear velocity in the world frame, and
    ball- and free-joint angular velocities in the joint's local frame.
    """
    qpos, qpos_dot = jax.jvp(lambda x: qpos_at_pose(hexapod, x), (pose,), (pose_dot,))
    m = hexapod.mj_model
    free, ball = int(mujoco.mjtJoint.mjJNT_FREE), int(mujoco.mjtJoint.mjJNT_BALL)
    qvel = jnp.zeros(m.nv, qpos.dtype)
    for joint in range(m.njnt):
        a, d, kind = int(m.jnt_qposadr[joint]), int(m.jnt_dofadr[joint]), int(m.jnt_type[joint])
        if kind == free:
            qvel = qvel.at[d : d + 3].set(qpos_dot[a : a + 3])
            a, d = a + 3, d + 3
        if kind in (free, ball):
            omega = _quat_rate_to_local_omega(qpos[a : a + 4], qpos_dot[a : a + 4])
            qvel = qvel.at[d : d + 3].set(omega)
        else:
            qvel = qvel.at[d].set(qpos_dot[a])
    return qvel


def closed_loop_plant(hexapod: MjxHexapod) -> Plant:
    """The `hexjax.control.closed_loop.Plant` of the MJX model: starts at the given pose and
    velocity, every loop closed.

    The step is MuJoCo's (`hexapod.model.opt.timestep`, its integrator): it must equal the
    control step. The disturbance enters as generalized force on the crank hinges. The plant
    runs its model as built, whatever a scenario's `plant_change` (its shift is dropped): the
    payload and friction that change during a run are the analytic plant's
    (`hexjax.control.plant_change`), which the tuning trains on.
    """
    dofs = np.array(hexapod.crank_dof)

    def init(pose, pose_dot):
        data = init_data(hexapod, pose)
        data = data.replace(qvel=qvel_at(hexapod, pose, pose_dot).astype(data.qvel.dtype))
        with jax.numpy_rank_promotion("allow"):  # MJX relies on it
            return mjx.forward(hexapod.model, data)

    def step_disturbed(data, tau, tau_dist, dt, shift):
        del dt, shift  # the model's own time step; its own masses and friction
        applied = data.qfrc_applied.at[dofs].set(tau_dist.astype(data.qfrc_applied.dtype))
        return step(hexapod, data.replace(qfrc_applied=applied), tau)

    def read(data):
        pose = plate_pose(hexapod, data)
        q, q_dot = crank_state(hexapod, data)
        finite = jnp.all(jnp.isfinite(data.qpos)) & jnp.all(jnp.isfinite(data.qvel))
        healthy = finite & jnp.all(ik_margin(hexapod.geometry, pose) > 0)
        real = jnp.result_type(float)  # the loop's precision, whatever the state's (Warp: f32)
        return PlantReading(pose.astype(real), q.astype(real), q_dot.astype(real), healthy)

    def select(stop, new, old):  # Warp's contacts are shared by the batch's worlds
        return new.where(stop, old)

    return Plant(init=init, step=step_disturbed, read=read, select=select)
