"""Multiple shooting: a recording cut into short windows, each replayed through the plant.

A window starts at its own initial state `(X, Ẋ)` (free in the fit, first guessed from the
measurements, so a wrong parameter guess cannot make the simulation diverge over the whole
recording) and is driven by the recorded torques as the servo applies them — the commands
through the servo's lag, plus its bias (`closed_loop.servo_torque`, over the whole recording,
so that each window starts with the lag's true state). Its residual is the predicted encoder
reading minus the measured one, `q(X) + offset − q_meas`, and, where a pose was recorded, the
predicted pose minus the measured one, each divided by its noise level. The plant is the
analytic one: `hexjax.mechanism.integrate.step` (RK4, torques held over a step) on
`parameters.plant_model`. Windows are vmapped.
"""

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hexjax.control.closed_loop import servo_torque
from hexjax.identification import parameters
from hexjax.mechanism import integrate, kinematics
from hexjax.mechanism.dynamics import Model, inverse_dynamics
from hexjax.mechanism.state_dynamics import pose_acceleration

__all__ = [
    "Noise",
    "Recording",
    "Windows",
    "applied_torques",
    "initial_states",
    "predict",
    "reference_torques",
    "residual_function",
    "window_starts",
]

STATE_SIZE = 12  # a window's free initial state: pose (6,) and its rate (6,)


class Recording(NamedTuple):
    """A recorded run, sampled at the control steps t_k = t_0 + k dt.

    Attributes:
      q: (N, 6) measured crank angles (what the encoders read), rad.
      tau: (N, 6) torque commanded over [t_k, t_k + dt), N·m.
      pose: (N, 6) measured plate pose, SI; None if not recorded.
      reference: (N, 6) the pose the controller was told to follow, SI; None if not recorded.
    """

    q: jax.Array
    tau: jax.Array
    pose: jax.Array | None = None
    reference: jax.Array | None = None


class Noise(NamedTuple):
    """Standard deviations the residuals are divided by.

    Attributes:
      angle: () of a measured crank angle, rad.
      position: () of a measured plate position, m.
      orientation: () of a measured plate angle, rad.
    """

    angle: jax.Array
    position: jax.Array
    orientation: jax.Array


class Windows(NamedTuple):
    """Where a recording's windows lie.

    Attributes:
      starts: (W,) int sample index of each window's first sample.
      steps: control steps each window simulates; it covers steps + 1 samples.
    """

    starts: np.ndarray
    steps: int


def window_starts(num_samples: int, steps: int, count: int) -> Windows:
    """`count` windows of `steps` steps spread evenly over `num_samples` samples (fewer if the
    recording is short: none overlaps another by more than half)."""
    last = num_samples - steps - 1
    if last < 0:
        raise ValueError(
            f"a window of {steps} steps needs {steps + 1} samples; {num_samples} given"
        )
    count = max(1, min(count, 2 * last // steps + 1))
    return Windows(np.linspace(0, last, count).round().astype(int), steps)


def applied_torques(params: parameters.PlantParameters, tau: jax.Array, dt: float) -> jax.Array:
    """(N, 6) the torque each servo applies over each step: the commands `tau` (N, 6) through
    the lag of `params`, from rest, plus its bias (`closed_loop.servo_torque`)."""

    def body(lagged, command):
        applied, lagged = servo_torque(params.torque_lag, params.torque_bias, lagged, command, dt)
        return lagged, applied

    return jax.lax.scan(body, jnp.zeros_like(tau[0]), tau)[1]


def reference_torques(model: Model, reference: jax.Array, dt: float) -> jax.Array:
    """(N, 6) the torques, N·m, that make `model` follow the poses `reference` (N, 6) sampled
    every `dt` s exactly (their rates and accelerations by central differences): what a closed
    loop commands, without its answer to the encoders' errors."""
    rate = jnp.gradient(reference, dt, axis=0)
    acceleration = jnp.gradient(rate, dt, axis=0)
    return jax.vmap(lambda x, v, a: inverse_dynamics(model, x, v, a))(reference, rate, acceleration)


def predict(model: Model, state: integrate.State, applied: jax.Array, dt: float) -> jax.Array:
    """(L + 1, 6) the poses of one window: `state` and the L RK4 steps under `applied` (L, 6)."""

    def body(state, tau):
        state = integrate.step(model, state, tau, dt, unroll=False, acceleration=pose_acceleration)
        return state, state.pose

    return jnp.concatenate([state.pose[None], jax.lax.scan(body, state, applied)[1]])


def _window_residuals(model, params, noise, dt, state, applied, q, pose):
    """(L + 1, c) one window's whitened residuals: angles (6), then the pose's (6) if given."""
    poses = predict(model, state, applied, dt)
    angles = jax.vmap(lambda x: kinematics.inverse_kinematics(model.geometry, x))(poses)
    parts = [kinematics.wrap_angle(angles + params.encoder_offset[None] - q) / noise.angle]
    if pose is not None:
        error = poses - pose
        parts += [
            error[:, :3] / noise.position,
            kinematics.wrap_angle(error[:, 3:]) / noise.orientation,
        ]
    return jnp.concatenate(parts, axis=-1)


def _slices(x: jax.Array, starts: np.ndarray, length: int) -> jax.Array:
    """(W, length, ...) the rows of `x` from each start."""
    index = jnp.asarray(starts)[:, None] + jnp.arange(length)[None]
    return x[index]


def residual_function(
    space: parameters.Space,
    base: parameters.PlantParameters,
    nominal: Model,
    windows: tuple[Windows, ...],
    noise: Noise,
    dt: float,
):
    """The fit's block residuals `(z (n,), s (W, 12), recordings) -> (W, (L + 1) c)`.

    Args:
      space: the free fields; z their coordinates (`parameters.to_coordinates`).
      base: the values of the fields that are not free.
      nominal: the nominal model the parameters modify.
      windows: each recording's windows, all of the same `steps`; s stacks their initial
        states `[X, Ẋ]` in this order.
      noise: the residuals' divisors.
      dt: the recordings' control step, s.

    The recordings (a tuple of `Recording`s, all with a pose or none) come as an argument, so
    that a compiled program takes them as data rather than holding them as constants.
    """

    def residuals(z, s, recordings):
        params = parameters.from_coordinates(space, z, base)
        model = parameters.plant_model(params, nominal)
        blocks, first = [], 0
        for recording, win in zip(recordings, windows, strict=True):
            count = win.starts.size
            states = integrate.State(s[first : first + count, :6], s[first : first + count, 6:])
            first += count
            applied = _slices(applied_torques(params, recording.tau, dt), win.starts, win.steps)
            q = _slices(recording.q, win.starts, win.steps + 1)
            pose = (
                None
                if recording.pose is None
                else _slices(recording.pose, win.starts, win.steps + 1)
            )
            one = lambda state, a, q, pose: _window_residuals(
                model, params, noise, dt, state, a, q, pose
            )
            blocks.append(jax.vmap(one)(states, applied, q, pose))
        out = jnp.concatenate(blocks)
        return out.reshape(out.shape[0], -1)

    return residuals


# A window's first state is guessed from a quadratic fitted to its first samples.
FIT_SAMPLES = 9


def _start_and_rate(x: jax.Array, starts: np.ndarray, dt: float) -> tuple[jax.Array, jax.Array]:
    """(W, 6) each window's value and rate at its start, from a least-squares quadratic over
    its first `FIT_SAMPLES` samples of `x` (N, 6)."""
    t = np.arange(FIT_SAMPLES) * dt
    fit = np.linalg.pinv(np.stack([np.ones_like(t), t, t**2], axis=1))  # (3, FIT_SAMPLES)
    coefficients = jnp.einsum("cs,wsj->wcj", fit, _slices(x, starts, FIT_SAMPLES))
    return coefficients[:, 0], coefficients[:, 1]


def initial_states(
    geom, recording: Recording, windows: Windows, offset: jax.Array, dt: float
) -> jax.Array:
    """(W, 12) a first guess of each window's state `[X, Ẋ]`: from the recorded pose where there
    is one, else by forward kinematics of the angles less the encoders' `offset` (6,) rad
    (`Ẋ = J⁻¹ q̇`)."""
    if recording.pose is not None:
        pose, rate = _start_and_rate(recording.pose, windows.starts, dt)
        return jnp.concatenate([pose, rate], axis=1)
    q, q_dot = _start_and_rate(recording.q - offset[None], windows.starts, dt)
    pose = jax.vmap(lambda q: kinematics.forward_kinematics(geom, q)[0])(q)
    rate = jax.vmap(lambda x, v: jnp.linalg.solve(kinematics.jacobian(geom, x), v))(pose, q_dot)
    return jnp.concatenate([pose, rate], axis=1)
