"""Fixed-step integration of the task-space dynamics (SPEC §3, §7: RK4 at 1 ms, as Simulink ode4).

The simulation state is `(X, Ẋ)`; joints are read by IK, so no forward kinematics runs inside
the loop. Torques are held constant over a step (zero-order hold, as a sampled controller
applies them). `step` is one pure function of one state, to sit inside `lax.scan`; `rollout`
is that scan.
"""

from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import ArrayLike, Float

from hexjax.mechanism.dynamics import Model, forward_dynamics

__all__ = ["Acceleration", "State", "TorqueFn", "rk4_step", "rollout", "state_derivative", "step"]


class State(NamedTuple):
    """Mechanical state of the platform.

    Attributes:
      pose: (6,) [x, y, z] m, [γ, β, α] rad.
      pose_dot: (6,) its time derivative, m/s and rad/s.
    """

    pose: jax.Array
    pose_dot: jax.Array


# A torque law: (t s, state) -> (6,) crank torques N·m.
TorqueFn = Callable[[jax.Array, State], jax.Array]

# Classical RK4 tableau: stage k_i = f(t + c_i dt, y + c_i dt k_{i−1}), y⁺ = y + dt Σ b_i k_i.
_RK4_NODES = np.array([0.0, 0.5, 0.5, 1.0])  # c_i
_RK4_WEIGHTS = np.array([1.0, 2.0, 2.0, 1.0]) / 6  # b_i


def rk4_step(
    vector_field: Callable[[jax.Array, Any], Any],
    t: Float[ArrayLike, ""],
    y: Any,
    dt: float,
    unroll: bool = True,
) -> Any:
    """One classical Runge–Kutta step of `dy/dt = f(t, y)` for a pytree state y.

    The four stages are a scan, so the vector field is traced once. Unrolled (the default),
    a loop of steps runs them without an inner loop, ~10% faster a closed-loop step on CPU;
    rolled, the vector field is also compiled once, which a program that differentiates a
    closed loop needs: the forward-mode gradient of a 1 s tuning rollout compiled in 142 s
    instead of 443 s (2-core CPU, shared).

    Args:
      vector_field: f(t, y) -> dy/dt, a pytree of y's structure.
      t: () time at the start of the step, s.
      y: state pytree.
      dt: step, s.
      unroll: whether to unroll the stages (static).

    Returns:
      y at t + dt.
    """

    def axpy(a, dy, base):  # base + a·dy, leaf by leaf, in the state's own dtypes
        return jax.tree.map(lambda b, d: b + (a * d).astype(b.dtype), base, dy)

    def stage(carry, coefficients):
        k_prev, y_next = carry
        node, weight = coefficients
        k = vector_field(t + node * dt, axpy(node * dt, k_prev, y))
        return (k, axpy(weight * dt, k, y_next)), None

    zeros = jax.tree.map(jnp.zeros_like, y)
    stages = (_RK4_NODES, _RK4_WEIGHTS)
    (_, y_next), _ = jax.lax.scan(stage, (zeros, y), stages, unroll=unroll)
    return y_next


# A forward dynamics: (model, pose, pose_dot, tau, tau_dist) -> pose_ddot, as
# `dynamics.forward_dynamics` (one state) or `state_dynamics.pose_acceleration` (states last).
Acceleration = Callable[..., jax.Array]


def state_derivative(
    model: Model,
    state: State,
    tau: ArrayLike,
    tau_dist: ArrayLike | None = None,
    acceleration: Acceleration = forward_dynamics,
) -> State:
    """`d(X, Ẋ)/dt = (Ẋ, Ẍ)` under crank torques `tau` (6,) and disturbance `tau_dist` (6,), N·m,
    Ẍ by ``acceleration``."""
    pose_ddot = acceleration(model, state.pose, state.pose_dot, tau, tau_dist)
    return State(state.pose_dot, pose_ddot)


def step(
    model: Model,
    state: State,
    tau: ArrayLike,
    dt: float,
    tau_dist: ArrayLike | None = None,
    unroll: bool = True,
    acceleration: Acceleration = forward_dynamics,
) -> State:
    """The state one RK4 step later, torques held over the step.

    Args:
      model: dynamic model.
      state: current state.
      tau: (6,) actuator torques, N·m.
      dt: step, s.
      tau_dist: (6,) disturbance torques at the cranks, N·m (sign: `hexjax.mechanism.dynamics`).
      unroll: unroll the RK4 stages (see `rk4_step`).
      acceleration: the forward dynamics (`Acceleration`).

    Returns:
      the `State` at t + dt.
    """
    field = lambda _, y: state_derivative(model, y, tau, tau_dist, acceleration)
    return rk4_step(field, 0.0, state, dt, unroll)


def rollout(
    model: Model,
    state: State,
    torques: ArrayLike | TorqueFn,
    dt: float,
    num_steps: int | None = None,
) -> State:
    """Fixed-step RK4 trajectory from `state`.

    Args:
      model: dynamic model.
      state: initial state at t = 0.
      torques: either a (N, 6) sequence, row k applied over [k dt, (k+1) dt), or a torque law
        `f(t, state) -> (6,)` sampled at the start of each step (zero-order hold).
      dt: step, s.
      num_steps: N; required for a torque law, the sequence's length otherwise.

    Returns:
      `State` with leading axis N + 1: the states at t = 0, dt, …, N dt.
    """
    if callable(torques):
        if num_steps is None:
            raise ValueError("rollout: num_steps is required when torques is a function")
    else:
        torques = jnp.asarray(torques)
        num_steps = torques.shape[0]

    def body(y, k):
        tau = torques(k * dt, y) if callable(torques) else torques[k]
        y_next = step(model, y, tau, dt)
        return y_next, y_next

    _, states = jax.lax.scan(body, state, jnp.arange(num_steps))
    return jax.tree.map(lambda s0, s: jnp.concatenate([s0[None], s]), state, states)
