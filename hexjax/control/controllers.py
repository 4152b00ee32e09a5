"""Sliding-mode and adaptive sliding-mode control of the crank angles (SPEC §7, thesis Ch. 4).

Joint tracking error `q_e = q_d − q`, sliding surface `s = q̇_e + Λ q_e`.

- SMC (Eq. 4-7): `τ = τ_eq + K switch(s)`, `τ_eq = M̂ (q̈_d + Λ q̇_e) + Ĉq̇ + Ĝ` from the
  *nominal* model. The model terms are evaluated along the desired motion `(X_d, Ẋ_d)`: the
  controller reads only the crank encoders, and the measured pose would need forward
  kinematics every step; along a tracked path the difference is of the order of the tracking
  error, which the switching and PD terms absorb.
- Adaptive PD (Eq. 4-9, 4-37/4-38): `τ = K_p(t) q_e + K_d(t) q̇_e` with
  `K̇_p = α1 (P2 q_e + P3 q̇_e) q_eᵀ`, `K̇_d = α2 (P2 q_e + P3 q̇_e) q̇_eᵀ` — full 6×6 gain
  matrices — and `P = [[P1, P2], [P2, P3]]` from `P D + Dᵀ P = −Q`, D the reference error
  dynamics `q̈_e + 2ξω q̇_e + ω² q_e = 0` (Eq. 4-16/4-17, 4-28).
- ASMC (Eq. 4-39): the sum of the two.

A controller is a pair of pure functions, as an optax `GradientTransformation`:
`init(params) -> state` and `update(params, state, measurement, target, dt) -> (tau, state)`;
params and state are NamedTuple pytrees of arrays, so a closed loop built on them is jitted,
vmapped over parameter sets and differentiated in its gains. A third, `targets(desired)`,
computes once, over the whole desired motion, what `update` needs of it at each step (the
nominal model along the path), so that a closed loop evaluates no model inside its loop.
The adaptive gains are integrated by the forward Euler rule at the control rate: the torque
at step k uses K(t_k).

`update` is written component-first: a measurement's fields are (6, ...), a gain matrix
(6, 6, ...), params (6, ...) or (...), any trailing axes elementwise — one run has none, and
`hexjax.control.batched_loop` runs a batch as one trailing (lane) axis, where every product
below is a few elementwise multiply-adds over the lanes rather than a batched matrix product.
"""

from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
from jaxtyping import ArrayLike

from hexjax.mechanism.dynamics import Model
from hexjax.mechanism.joint_space import JointSpaceDynamics, joint_space
from hexjax.mechanism.motion import Motion

__all__ = [
    "ASMCParams",
    "AdaptivePDParams",
    "AdaptivePDState",
    "Controller",
    "EmptyState",
    "Measurement",
    "SWITCHING_FUNCTIONS",
    "SlidingModeParams",
    "Target",
    "adaptive_pd",
    "adaptive_sliding_mode",
    "error_dynamics_matrix",
    "gain_diagonals",
    "joint_errors",
    "make_controller",
    "sliding_mode",
    "solve_lyapunov",
    "switch",
]

N_JOINTS = 6


class Measurement(NamedTuple):
    """What the controller reads: the crank encoders.

    Attributes:
      q: (6,) crank angles, rad.
      q_dot: (6,) crank speeds, rad/s.
    """

    q: jax.Array
    q_dot: jax.Array


class SlidingModeParams(NamedTuple):
    """Parameters of the SMC term (each (6,): a diagonal, one value per joint)."""

    surface_slope: jax.Array  # Λ in s = q̇_e + Λ q_e, 1/s
    switching_gain: jax.Array  # K, N·m
    boundary_layer: jax.Array  # φ, width of saturation / tanh on s, rad/s


class AdaptivePDParams(NamedTuple):
    """Parameters of the adaptive PD term (Table 5-4; each (6,) a diagonal unless stated)."""

    kp_rate: jax.Array  # α1
    kd_rate: jax.Array  # α2
    kp_initial: jax.Array  # K_p(0), N·m/rad
    kd_initial: jax.Array  # K_d(0), N·m·s/rad
    natural_frequency: jax.Array  # ω, rad/s
    damping_ratio: jax.Array  # ξ
    lyapunov_weight: jax.Array  # () Q = this × I₁₂


class ASMCParams(NamedTuple):
    """Parameters of the adaptive sliding-mode controller: both terms."""

    sliding: SlidingModeParams
    adaptive: AdaptivePDParams


class EmptyState(NamedTuple):
    """State of a memoryless controller."""


class AdaptivePDState(NamedTuple):
    """State of the adaptive PD term.

    Attributes:
      kp: (6, 6) K_p(t), N·m/rad.
      kd: (6, 6) K_d(t), N·m·s/rad.
      error_weights: (6, 12) `[P2 P3]`, the rows of P that weigh `z = [q_e; q̇_e]` (Eq. 4-26).
    """

    kp: jax.Array
    kd: jax.Array
    error_weights: jax.Array


class Target(NamedTuple):
    """What a controller tracks: the desired motion, at one step or (leading axis N) at all.

    Attributes:
      reference: the desired motion.
      nominal: the controller's model along it, `joint_space.joint_space` at `(X_d, Ẋ_d)`;
        None for a controller without a model.
    """

    reference: Motion
    nominal: JointSpaceDynamics | None = None


# update(params, state, measurement, target, dt) -> (tau (6,) N·m, state).
UpdateFn = Callable[[Any, Any, Measurement, Target, float], tuple[jax.Array, Any]]


class Controller(NamedTuple):
    """A controller as pure functions (the optax pattern).

    Attributes:
      init: `init(params) -> state`.
      update: `update(params, state, measurement, target, dt) -> (tau (6,) N·m, state)`, with
        one step's `Target`.
      targets: `targets(desired) -> Target` over all N steps of a `Motion`: batched, run
        once before the loop.
    """

    init: Callable[[Any], Any]
    update: UpdateFn
    targets: Callable[[Motion], Target] = Target


_SWITCHES: dict[str, Callable[[jax.Array, jax.Array], jax.Array]] = {
    "sign": lambda s, phi: jnp.sign(s),  # thesis Eq. 4-7
    "saturation": lambda s, phi: jnp.clip(s / phi, -1.0, 1.0),  # linear inside the layer
    "tanh": lambda s, phi: jnp.tanh(s / phi),
}
SWITCHING_FUNCTIONS = tuple(_SWITCHES)


def switch(s: ArrayLike, boundary_layer: ArrayLike, kind: str) -> jax.Array:
    """Switching function of the sliding variable, elementwise, in [−1, 1].

    Args:
      s: (6,) sliding variable, rad/s.
      boundary_layer: (6,) φ, rad/s; unused by `sign`.
      kind: `sign` (thesis Eq. 4-7), `saturation` (sat(s/φ), linear inside the boundary layer)
        or `tanh` (tanh(s/φ)).
    """
    if kind not in _SWITCHES:
        raise ValueError(f"switching function {kind!r}: one of {', '.join(SWITCHING_FUNCTIONS)}")
    return _SWITCHES[kind](s, boundary_layer)


def joint_errors(measurement: Measurement, reference: Motion) -> tuple[jax.Array, jax.Array]:
    """Tracking errors `q_e = q_d − q` (6,) rad and `q̇_e` (6,) rad/s at one step."""
    return reference.q - measurement.q, reference.q_dot - measurement.q_dot


def error_dynamics_matrix(natural_frequency: ArrayLike, damping_ratio: ArrayLike) -> jax.Array:
    """(12, 12) `D = [[0, I], [−ω² I, −2ξω I]]` of `ż = D z`, `z = [q_e; q̇_e]` (Eq. 4-17).

    Args:
      natural_frequency: (6,) ω_i, rad/s.
      damping_ratio: (6,) ξ_i.
    """
    zero, eye = jnp.zeros((N_JOINTS, N_JOINTS)), jnp.eye(N_JOINTS)
    stiffness = jnp.diag(natural_frequency**2)
    damping = jnp.diag(2 * damping_ratio * natural_frequency)
    return jnp.block([[zero, eye], [-stiffness, -damping]])


def solve_lyapunov(a: ArrayLike, q: ArrayLike) -> jax.Array:
    """The symmetric P of `P A + Aᵀ P = −Q` (Eq. 4-28), A (n, n) Hurwitz, Q (n, n) symmetric.

    Solved as the linear system `(I ⊗ Aᵀ + Aᵀ ⊗ I) vec(P) = −vec(Q)` (row-major vec), so it is
    differentiable in A and Q; n² unknowns, meant for small n (12 here).
    """
    n = a.shape[0]
    eye = jnp.eye(n, dtype=a.dtype)
    operator = jnp.kron(eye, a.T) + jnp.kron(a.T, eye)
    p = jnp.linalg.solve(operator, -q.reshape(n * n)).reshape(n, n)
    return 0.5 * (p + p.T)


def _adaptive_init(params: AdaptivePDParams) -> AdaptivePDState:
    d = error_dynamics_matrix(params.natural_frequency, params.damping_ratio)
    p = solve_lyapunov(d, params.lyapunov_weight * jnp.eye(2 * N_JOINTS, dtype=d.dtype))
    return AdaptivePDState(
        kp=jnp.diag(params.kp_initial),
        kd=jnp.diag(params.kd_initial),
        error_weights=p[N_JOINTS:],
    )


def _matvec(matrix: ArrayLike, vector: ArrayLike) -> jax.Array:
    """(n, ...) products of matrices (n, m, ...) and vectors (m, ...), any trailing axes."""
    return jnp.sum(matrix * vector[None], axis=1)


def _adaptive_update(
    params: AdaptivePDParams,
    state: AdaptivePDState,
    measurement: Measurement,
    target: Target,
    dt: float,
) -> tuple[jax.Array, AdaptivePDState]:
    q_e, q_e_dot = joint_errors(measurement, target.reference)
    tau = _matvec(state.kp, q_e) + _matvec(state.kd, q_e_dot)
    weights = state.error_weights
    weighted = _matvec(weights[:, :N_JOINTS], q_e) + _matvec(weights[:, N_JOINTS:], q_e_dot)
    kp_rate = params.kp_rate[:, None] * weighted[:, None] * q_e[None]  # Eq. 4-37
    kd_rate = params.kd_rate[:, None] * weighted[:, None] * q_e_dot[None]
    return tau, state._replace(kp=state.kp + dt * kp_rate, kd=state.kd + dt * kd_rate)


def adaptive_pd() -> Controller:
    """The adaptive PD compensator alone (Eq. 4-9, 4-37); params `AdaptivePDParams`."""
    return Controller(_adaptive_init, _adaptive_update)


def _sliding_torque(
    switching: str, params: SlidingModeParams, measurement: Measurement, target: Target
) -> jax.Array:
    """(6,) `τ_eq + K switch(s)`, N·m, with the nominal model along the desired motion."""
    q_e, q_e_dot = joint_errors(measurement, target.reference)
    surface = q_e_dot + params.surface_slope * q_e
    model = target.nominal
    tau_eq = (
        _matvec(model.mass_matrix, target.reference.q_ddot + params.surface_slope * q_e_dot)
        + model.coriolis_forces
        + model.gravity_forces
    )
    return tau_eq + params.switching_gain * switch(surface, params.boundary_layer, switching)


def sliding_mode(nominal: Model, switching: str = "sign") -> Controller:
    """Conventional SMC (Eq. 4-7); params `SlidingModeParams`, state `EmptyState`.

    Args:
      nominal: the model the controller believes in (not the plant's, in mismatch cases).
      switching: `sign`, `saturation` or `tanh` (see `switch`).
    """
    switch(jnp.zeros(()), jnp.ones(()), switching)  # an unknown kind fails here, not in a trace

    def update(params, state, measurement, target, dt):
        del dt
        return _sliding_torque(switching, params, measurement, target), state

    def targets(desired):
        along = jax.vmap(joint_space, (None, 0, 0))(nominal, desired.pose, desired.pose_dot)
        return Target(desired, along)

    return Controller(lambda params: EmptyState(), update, targets)


def adaptive_sliding_mode(nominal: Model, switching: str = "sign") -> Controller:
    """ASMC, `τ_SMC + τ_adap` (Eq. 4-39); params `ASMCParams`, state `AdaptivePDState`.

    Args:
      nominal: the model the controller believes in.
      switching: `sign`, `saturation` or `tanh` (see `switch`).
    """
    smc = sliding_mode(nominal, switching)

    def update(params, state, measurement, target, dt):
        tau_smc, _ = smc.update(params.sliding, EmptyState(), measurement, target, dt)
        tau_adap, state = _adaptive_update(params.adaptive, state, measurement, target, dt)
        return tau_smc + tau_adap, state

    return Controller(lambda params: _adaptive_init(params.adaptive), update, smc.targets)


def make_controller(nominal: Model, kind: str, switching: str = "sign") -> Controller:
    """The controller of a kind: `asmc`, `smc` or `adaptive_pd`.

    Its params are as `hexjax.config.convert.controller_params` builds them from a config.

    Args:
      nominal: the controller's model (unused by `adaptive_pd`).
      kind: controller name, as the config's `control.controller`.
      switching: switching function of the SMC term (see `switch`).
    """
    if kind == "smc":
        return sliding_mode(nominal, switching)
    if kind == "adaptive_pd":
        return adaptive_pd()
    if kind == "asmc":
        return adaptive_sliding_mode(nominal, switching)
    raise ValueError(f"controller {kind!r}: one of asmc, smc, adaptive_pd")


def gain_diagonals(state: Any, like: ArrayLike) -> tuple[jax.Array, jax.Array]:
    """Diagonals (6, ...) of K_p and K_d (6, 6, ...) in a controller state; zeros of the
    shape and type of ``like`` (6, ...) for a controller without them."""
    if isinstance(state, AdaptivePDState):
        diagonal = lambda gains: jnp.stack([gains[i, i] for i in range(N_JOINTS)])
        return diagonal(state.kp), diagonal(state.kd)
    zeros = jnp.zeros_like(like)
    return zeros, zeros
