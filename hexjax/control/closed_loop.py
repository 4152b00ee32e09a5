"""The closed loop: a controller on a plant along a desired motion, one `lax.scan` (SPEC §7).

Each control step (1 ms, thesis: Simulink ode4): read the plant, pass the reading through the
crank encoders (quantisation, noise), compute the controller's torque, saturate it at the
servo's torque limit, and advance the plant by one step under it plus the disturbance
`τ_d(t) = A sin(2π t / T)` on every servo (added to the actuator torque, as thesis Case 1),
the plant as the scenario's `plant_change` has shifted it by then (`hexjax.control.plant_change`:
a payload picked up or put down, friction rising; `jnp.where` on the time, so changing and
steady scenarios share one program). A `Plant` is three pure functions of its state:
`analytic_plant` (RK4, `hexjax.mechanism.integrate`, on the closed-form
`hexjax.mechanism.state_dynamics` or the autodiff `hexjax.mechanism.dynamics`) here, the
MuJoCo one in `hexjax.mjx.plant.closed_loop_plant`.

Divergence: the scan carries a flag. A step whose crank error exceeds the bound, whose torque
is not finite, or whose next state is not finite or leaves the reachable set, marks the run
diverged at that time; from then on the plant and controller states are frozen (`jnp.where`),
so a diverged run ends with the last healthy state, never with NaN, and reports the time.

`closed_loop` is one pure function of one run: jit it, vmap it over parameter sets or keys,
differentiate it in the controller's params. Its scan (`run`, `loop_step`) is written
component-first, so that `hexjax.control.batched_loop` runs a batch through it as lanes.
"""

import functools
from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
from jaxtyping import Array, ArrayLike, Float

from hexjax.control import controllers, plant_change
from hexjax.control.plant_change import PlantChange
from hexjax.mechanism import integrate, kinematics, state_dynamics
from hexjax.mechanism.dynamics import Model, forward_dynamics
from hexjax.mechanism.motion import Motion

__all__ = [
    "LoopCarry",
    "Plant",
    "PlantReading",
    "Rollout",
    "Scenario",
    "Trace",
    "analytic_plant",
    "closed_loop",
    "disturbance",
    "encoders",
    "initial_carry",
    "loop_step",
    "run",
]


class PlantReading(NamedTuple):
    """What the plant's sensors read at one instant.

    Attributes:
      pose: (6,) plate pose as a 6-DOF body sensor reads it, SI.
      q: (6,) crank angles, rad.
      q_dot: (6,) crank speeds, rad/s.
      healthy: () bool, state finite and every leg within reach.
    """

    pose: jax.Array
    q: jax.Array
    q_dot: jax.Array
    healthy: jax.Array


def _select(stop: jax.Array, new: Any, old: Any) -> Any:
    """The pytree ``old`` where ``stop``, else ``new``, leaf by leaf."""
    return jax.tree.map(lambda n, o: jnp.where(stop, o, n), new, old)


class Plant(NamedTuple):
    """A plant as pure functions of its state (an `integrate.State` or an `mjx.Data`).

    Attributes:
      init: (pose (6,), pose_dot (6,)) -> state.
      step: (state, tau (6,) N·m, tau_dist (6,) N·m, dt s, shift) -> state one step later,
        the plant shifted from its model by ``shift`` (a `plant_change.PlantShift`) over it.
      read: state -> `PlantReading`.
      select: (stop, new state, old state) -> old where `stop` (a bool, scalar or per lane),
        else new: how the loop freezes a diverged run's state; elementwise by default.
    """

    init: Callable[[jax.Array, jax.Array], Any]
    step: Callable[[Any, jax.Array, jax.Array, float, plant_change.PlantShift], Any]
    read: Callable[[Any], PlantReading]
    select: Callable[[jax.Array, Any, Any], Any] = _select


def analytic_plant(model: Model, unroll_stages: bool = True, closed_form: bool = True) -> Plant:
    """The analytic model (`hexjax.mechanism.dynamics`) integrated by RK4, from the given state.

    Args:
      model: the plant's dynamic model.
      unroll_stages: unroll the RK4 stages (`integrate.rk4_step`): faster to run, slower to
        compile; a program that differentiates the loop rolls them.
      closed_form: the pose acceleration by `state_dynamics.pose_acceleration` (written out,
        component-first: a batch's states may trail as lanes; the default) instead of the
        autodiff `dynamics.forward_dynamics` (one state), its reference: a 10 s run of the
        thesis's loop runs in 0.64 s instead of 1.11 s on the 2-core CPU and compiles in
        6.5 s instead of 8.9 s.
    """
    geom = model.geometry
    acceleration = state_dynamics.pose_acceleration if closed_form else forward_dynamics

    def read(state):
        q, q_dot = jax.jvp(
            lambda x: kinematics.inverse_kinematics(geom, x), (state.pose,), (state.pose_dot,)
        )
        reaches = kinematics.ik_margin(geom, state.pose) > 0
        healthy = jnp.all(jnp.isfinite(q_dot) & reaches, axis=0)
        return PlantReading(state.pose, q, q_dot, healthy)

    return Plant(
        init=integrate.State,
        step=lambda state, tau, tau_dist, dt, shift: integrate.step(
            plant_change.shifted(model, shift),
            state,
            tau,
            dt,
            tau_dist,
            unroll_stages,
            acceleration,
        ),
        read=read,
    )


class Scenario(NamedTuple):
    """Conditions of a run besides plant and controller; every field a () array leaf (but
    `encoder_offset` and `plant_change`), SI.

    Attributes:
      torque_limit: servo saturation, N·m.
      disturbance_amplitude: A of τ_d = A sin(2π t / T) on every servo, N·m.
      disturbance_period: T, s.
      encoder_resolution: angle quantisation step, rad; 0 for none.
      encoder_noise: σ of Gaussian noise on the angles, rad.
      speed_noise: σ of Gaussian noise on the speeds, rad/s.
      divergence_error: crank error |q_e| beyond which the run counts as diverged, rad.
      torque_lag: time constant of a first-order lag between the saturated command and the
        torque the servo applies, s; 0 for none (unknown to the controller).
      torque_bias: constant torque error added to every servo's applied torque, N·m.
      encoder_offset: (6,) what each encoder reads at a true angle of zero (its zero's error),
        rad, before quantisation.
      plant_change: how the plant changes during the run (`plant_change.steady()`: never).
    """

    torque_limit: jax.Array
    disturbance_amplitude: jax.Array
    disturbance_period: jax.Array
    encoder_resolution: jax.Array
    encoder_noise: jax.Array
    speed_noise: jax.Array
    divergence_error: jax.Array
    torque_lag: jax.Array
    torque_bias: jax.Array
    encoder_offset: jax.Array
    plant_change: PlantChange


def disturbance(scenario: Scenario, t: Float[ArrayLike, ""]) -> Float[Array, "6 ..."]:
    """(6,) τ_d(t) = A sin(2π t / T) on every servo, N·m ((6, ...) of a scenario's fields
    (...))."""
    value = scenario.disturbance_amplitude * jnp.sin(2 * jnp.pi * t / scenario.disturbance_period)
    return jnp.broadcast_to(value, (controllers.N_JOINTS, *jnp.shape(value)))


@jax.custom_jvp
def quantised(q: ArrayLike, step: ArrayLike) -> jax.Array:
    """``step · round(q / step)``: angles q (any shape, rad) read to a resolution ``step``
    (broadcast with q, rad), its derivative straight-through.

    The rounding's own derivative is zero almost everywhere: through it a gradient would see
    the controller blind to the plant's response on that encoder, the loss's slope as if the
    loop were open. Its tangent is instead that of the unquantised angle (the straight-
    through estimator), so a tuning's gradient follows the closed loop the quantiser reads;
    the values are the rounded ones.
    """
    return step * jnp.round(q / step)


@quantised.defjvp
def _quantised_jvp(primals, tangents):
    q, step = primals
    q_dot, _ = tangents
    return quantised(q, step), jnp.broadcast_to(q_dot, jnp.broadcast_shapes(q.shape, step.shape))


def encoders(
    scenario: Scenario, reading: PlantReading, noise: ArrayLike
) -> controllers.Measurement:
    """The controller's measurement: angles offset by the encoders' zeros and quantised
    (`quantised`), angles and speeds with noise.

    Args:
      scenario: sensor resolution and noise levels.
      reading: the plant's state.
      noise: (2, 6) standard normal draws, for the angles and the speeds.
    """
    resolution = scenario.encoder_resolution
    step = jnp.where(resolution > 0, resolution, 1.0)
    q = reading.q + scenario.encoder_offset
    q = jnp.where(resolution > 0, quantised(q, step), q)
    return controllers.Measurement(
        q=q + scenario.encoder_noise * noise[0],
        q_dot=reading.q_dot + scenario.speed_noise * noise[1],
    )


def servo_torque(lag: ArrayLike, bias: ArrayLike, lagged: ArrayLike, command: ArrayLike, dt: float):
    """The torque a servo applies over the next step, (6,) N·m, and its new lag state.

    `y ← y + (1 − e^{−dt/T}) (u − y)` (the exact step of a first-order lag of time constant T
    under a held command u; y = u where T = 0), then the bias added.

    Args:
      lag: () T, s (a `Scenario`'s torque_lag).
      bias: () or (6,) torque added to every servo's, N·m (its torque_bias).
      lagged: (6,) y, the lag's state.
      command: (6,) u, the saturated command.
      dt: control step, s.
    """
    gain = -jnp.expm1(-dt / jnp.where(lag > 0, lag, 1.0))
    lagged = jnp.where(lag > 0, lagged + gain * (command - lagged), command)
    return lagged + bias, lagged


class Trace(NamedTuple):
    """One run sampled at the control steps t_k = k dt (leading axis N).

    Attributes:
      pose: (N, 6) plate pose read at t_k, SI.
      q: (N, 6) crank angles, rad.
      q_dot: (N, 6) crank speeds, rad/s.
      tau: (N, 6) torque commanded over [t_k, t_k + dt), saturated at the limit, N·m (the
        servo applies it through the scenario's lag and bias).
      tau_command: (N, 6) the controller's torque before saturation, N·m.
      kp: (N, 6) diagonal of K_p(t_k), N·m/rad (zeros without an adaptive term).
      kd: (N, 6) diagonal of K_d(t_k), N·m·s/rad.
      q_measured: (N, 6) the encoders' reading of the angles that the controller got, rad.
    """

    pose: jax.Array
    q: jax.Array
    q_dot: jax.Array
    tau: jax.Array
    tau_command: jax.Array
    kp: jax.Array
    kd: jax.Array
    q_measured: jax.Array


class Rollout(NamedTuple):
    """A closed-loop run.

    Attributes:
      trace: the `Trace`; after divergence it repeats the last healthy state.
      diverged: () bool.
      diverged_step: () int, the step k at which it diverged; N if it did not.
    """

    trace: Trace
    diverged: jax.Array
    diverged_step: jax.Array


def closed_loop(
    plant: Plant,
    controller: controllers.Controller,
    params: Any,
    desired: Motion,
    scenario: Scenario,
    key: ArrayLike,
    dt: float,
    checkpoint_chunk: int | None = None,
) -> Rollout:
    """Run a controller on a plant along a desired motion, as one `lax.scan`.

    The plant starts at the desired pose and velocity of t = 0, its servos at zero torque.

    Args:
      plant: the plant.
      controller: the controller.
      params: its params pytree.
      desired: the desired `Motion` at the N control steps (no torques needed).
      scenario: disturbance, sensors, saturation, divergence bound.
      key: PRNG key of the sensor noise.
      dt: control step, s.
      checkpoint_chunk: for reverse-mode gradients: the scan runs as chunks of this many
        steps (it must divide N), each under `jax.checkpoint`, so that the backward pass
        keeps one carry a chunk and recomputes the chunk's steps: memory O(N / chunk + chunk)
        steps instead of O(N). None: one plain scan.

    Returns:
      the `Rollout`.
    """
    noise = jax.random.normal(key, (desired.t.shape[0], 2, controllers.N_JOINTS), desired.q.dtype)
    start = integrate.State(desired.pose[0], desired.pose_dot[0])
    return run(
        plant,
        controller,
        params,
        controller.init(params),
        controller.targets(desired),
        start,
        scenario,
        noise,
        dt,
        checkpoint_chunk,
    )


class LoopCarry(NamedTuple):
    """What the closed loop's scan carries from one control step to the next.

    Attributes:
      state: the plant's state.
      reading: its `PlantReading`.
      controller: the controller's state.
      servo: (6,) the servos' lag state, N·m.
      diverged: () bool, the run has diverged.
      diverged_step: () int, the step it diverged at; N if it has not.
    """

    state: Any
    reading: PlantReading
    controller: Any
    servo: jax.Array
    diverged: jax.Array
    diverged_step: jax.Array


def initial_carry(
    plant: Plant, controller_state: Any, start: integrate.State, num_steps: int
) -> LoopCarry:
    """The `LoopCarry` at t = 0: the plant at ``start``, its servos at zero torque."""
    state = plant.init(start.pose, start.pose_dot)
    reading = plant.read(state)
    never = jnp.full(jnp.shape(reading.healthy), num_steps)
    diverged = jnp.zeros_like(reading.healthy)  # False
    return LoopCarry(state, reading, controller_state, jnp.zeros_like(reading.q), diverged, never)


def loop_step(
    plant: Plant,
    controller: controllers.Controller,
    params: Any,
    scenario: Scenario,
    dt: float,
) -> Callable[[LoopCarry, tuple], tuple[LoopCarry, Trace]]:
    """The closed loop's control step as a scan body: ``(carry, (target, k, noise)) ->
    (carry, trace row)``, with one step's `controllers.Target`, its index k and its (2, 6)
    encoder noise draws.

    Written component-first: every array of one run — a pose (6,), a gain matrix (6, 6), a
    scenario's () fields — may carry the same trailing axes, which every operation treats
    elementwise; `hexjax.control.batched_loop` runs a batch of runs so, as one trailing
    (lane) axis.
    """

    def body(carry: LoopCarry, inputs) -> tuple[LoopCarry, Trace]:
        state, reading, ctrl_state, servo, diverged, diverged_step = carry
        target, k, noise = inputs
        measurement = encoders(scenario, reading, noise)
        command, ctrl_next = controller.update(params, ctrl_state, measurement, target, dt)
        tau = jnp.clip(command, -scenario.torque_limit, scenario.torque_limit)
        lag, bias = scenario.torque_lag, scenario.torque_bias
        applied, servo_next = servo_torque(lag, bias, servo, tau, dt)
        shift = plant_change.shift_at(scenario.plant_change, k * dt)
        state_next = plant.step(state, applied, disturbance(scenario, k * dt), dt, shift)
        reading_next = plant.read(state_next)
        error = jnp.max(jnp.abs(kinematics.wrap_angle(target.reference.q - reading.q)), axis=0)
        failed = (
            (error > scenario.divergence_error)
            | ~jnp.all(jnp.isfinite(tau), axis=0)
            | ~reading_next.healthy
        )
        stop = diverged | failed
        keep = functools.partial(_select, stop)
        kp, kd = controllers.gain_diagonals(ctrl_state, tau)
        out = Trace(reading.pose, reading.q, reading.q_dot, tau, command, kp, kd, measurement.q)
        carry = LoopCarry(
            plant.select(stop, state_next, state),
            keep(reading_next, reading),
            keep(ctrl_next, ctrl_state),
            keep(servo_next, servo),
            stop,
            jnp.where(failed & ~diverged, k, diverged_step),
        )
        return carry, out

    return body


def run(
    plant: Plant,
    controller: controllers.Controller,
    params: Any,
    controller_state: Any,
    targets: controllers.Target,
    start: integrate.State,
    scenario: Scenario,
    noise: ArrayLike,
    dt: float,
    checkpoint_chunk: int | None = None,
) -> Rollout:
    """The scan of `closed_loop`, from the controller's first state and its targets.

    Component-first as `loop_step`: with the batch as every array's trailing axis, the
    `Rollout`'s trace has the steps first and the lanes last.

    Args:
      plant, controller, params: as `closed_loop`'s.
      controller_state: ``controller.init(params)``.
      targets: ``controller.targets(desired)``, the N steps leading.
      start: the plant's state at t = 0, at rest in its servos.
      scenario: as `closed_loop`'s.
      noise: (N, 2, 6, ...) standard normal draws of the encoders' angle and speed noise.
      dt, checkpoint_chunk: as `closed_loop`'s.
    """
    num_steps = noise.shape[0]
    carry = initial_carry(plant, controller_state, start, num_steps)
    body = loop_step(plant, controller, params, scenario, dt)
    inputs = (targets, jnp.arange(num_steps), noise)
    carry, trace = _scan(body, carry, inputs, checkpoint_chunk)
    return Rollout(trace, carry.diverged, carry.diverged_step)


def _scan(body, carry, inputs, chunk: int | None):
    """`lax.scan(body, carry, inputs)`, or the same as an outer scan over chunks of `chunk`
    steps whose inner scans are rematerialised in the backward pass (`jax.checkpoint`)."""
    if chunk is None:
        return jax.lax.scan(body, carry, inputs)
    num_steps = jax.tree.leaves(inputs)[0].shape[0]
    if num_steps % chunk:
        raise ValueError(f"checkpoint_chunk = {chunk} must divide the {num_steps} steps")
    split = lambda x: x.reshape(num_steps // chunk, chunk, *x.shape[1:])
    chunk_body = jax.checkpoint(lambda c, xs: jax.lax.scan(body, c, xs))
    carry, out = jax.lax.scan(chunk_body, carry, jax.tree.map(split, inputs))
    return carry, jax.tree.map(lambda x: x.reshape(num_steps, *x.shape[2:]), out)
