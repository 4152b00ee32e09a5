"""Gradient tuning of the adaptive sliding-mode controller through the closed loop (SPEC §7).

The tuned parameters `θ` are the logarithms of the seven positive ASMC parameters of
`TUNED` — α1, α2, Λ, K, φ, K_p(0), K_d(0) — one value shared by the six joints ((7,) θ) or one
a joint ((7, 6) θ); the rest of the controller's parameters (ω, ξ, Q) stay as given.

The loss of θ is the mean (or the mean of the worst fraction, `loss`'s ``tail``), over a
vmapped `Batch` of training scenarios, of

    worst / worst₀ + w_c · max(0, chattering / chattering₀ − m)² + w_τ · excess / τ_max²

with `worst` a soft maximum (temperature `smooth_max`, mm or deg) of the six task-space RMSEs,
`chattering` the total variation of the torque per second, and `excess` the mean squared
torque commanded beyond the servo limit; the subscript ₀ marks the scenario's figures under
the initial parameters (`Metrics` of `evaluate`), so every scenario weighs alike. The
chattering term is a squared hinge (smooth, C¹, zero up to its knee) on each scenario's
chattering relative to its own initial chattering, knee at `m` (`Weights.chattering_margin`).
A knee below 1 asks every training scenario to chatter less than the initial parameters do;
where the torque's variation is the tracking torque itself (a noise-free path the initial
parameters already track, as the thesis's nominal path) no parameters can, and the push only
trades tracking away (measured: 0.95 held the nominal scenario at its start value throughout
while the others lost tracking), so the default knee is 1. The loss starts at
1 + w_c · max(0, 1 − m)² (+ the torque term). A run that diverges is frozen at its last
healthy state by the closed loop, so its loss is large but finite.

Chattering as a constraint instead (a `Constraint`): every scenario's chattering ratio
`c_s = chattering / chattering₀ − limit ≤ 0`, held by the augmented Lagrangian (Powell–
Hestenes–Rockafellar): the hinge gives way to `mean_s (max(0, λ_s + ρ c_s)² − λ_s²) / 2ρ`,
and after each step every multiplier moves to `max(0, λ_s + ρ c_s)` at the step's θ, so a
scenario that keeps chattering beyond its limit is pushed harder each step, one that keeps
within it not at all; tracking is never bought with chatter on a training plant.

Gradients: reverse mode (`jax.grad` through the scan in `jax.checkpoint`ed chunks, memory
O(N / chunk + chunk) steps) or forward mode (`jax.jacfwd`, one tangent a parameter, memory of
one rollout). On the default batch (five 3 s scenarios, 2-core CPU) the reverse gradient cost
4.0× the loss and the forward one 6.2×, measured in one process. The plant's RK4 stages are
rolled in these programs (`closed_loop.analytic_plant`), which cuts their compile time
threefold. The optimiser is optax's adam (β1 ``momentum``, ε ``epsilon``) on a rate that rises from
a tenth of its peak over a warmup and then cosine-decays back to a tenth (`schedule`), after
`clip_by_global_norm`, inside `apply_if_finite`, so a step whose gradient is not finite is
skipped instead of poisoning θ; parameters named ``fixed`` keep their start (e.g. the
switching gain K, whose value sets the chattering of a deployment with sign switching). The
loss along adam's path is not monotone (on the default batch, 20 steps: the last 0.8978, the
best 0.8925; at a peak rate of 1 after a warmup, β1 0.5: 1.376 after the fourth, 0.7859 after
the 14th, 0.8133 after the 17th), so the tuned θ is the evaluated one of the lowest loss
(`TuneState.best`).
"""

from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import optax
from jaxtyping import ArrayLike

from hexjax.control import closed_loop, controllers, tracking
from hexjax.control.closed_loop import Rollout, Scenario
from hexjax.control.controllers import ASMCParams
from hexjax.mechanism.dynamics import Model
from hexjax.mechanism.motion import Motion

__all__ = [
    "TUNED",
    "Batch",
    "Constraint",
    "Metrics",
    "TuneState",
    "Weights",
    "augmented_lagrangian",
    "chattering_hinge",
    "constraint_violation",
    "evaluate",
    "from_params",
    "init",
    "loss",
    "make_step",
    "metrics",
    "optimizer",
    "schedule",
    "start",
    "tail_mean",
    "to_params",
    "unit_metrics",
    "updated_multipliers",
]

# ASMC parameters tuned: (term of `ASMCParams`, field).
TUNED = (
    ("adaptive", "kp_rate"),
    ("adaptive", "kd_rate"),
    ("sliding", "surface_slope"),
    ("sliding", "switching_gain"),
    ("sliding", "boundary_layer"),
    ("adaptive", "kp_initial"),
    ("adaptive", "kd_initial"),
)


class Batch(NamedTuple):
    """Training scenarios, every leaf with a leading axis S.

    Attributes:
      plant: the plants' `Model`s (their mismatch: mass, payload, friction).
      scenario: `closed_loop.Scenario`s (disturbance, sensors, servo lag and bias).
      desired: the desired `Motion`s, N steps each.
      key: (S, …) PRNG keys of the sensor noise.
    """

    plant: Model
    scenario: Scenario
    desired: Motion
    key: jax.Array


class Weights(NamedTuple):
    """Settings of the loss (see the module docstring); () arrays."""

    smooth_max: jax.Array  # temperature of the worst-axis soft maximum, mm or deg
    chattering: jax.Array  # w_c
    torque: jax.Array  # w_τ
    chattering_margin: jax.Array  # m, the knee of the hinge on chattering / chattering₀


class Constraint(NamedTuple):
    """Chattering held as a constraint (module docstring); () arrays.

    Attributes:
      limit: the largest chattering / chattering₀ allowed a scenario (1.05: 5 % more than the
        initial parameters').
      penalty: ρ of the augmented Lagrangian.
    """

    limit: jax.Array
    penalty: jax.Array


class Metrics(NamedTuple):
    """Figures of one run (or, with a leading axis, of a batch).

    Attributes:
      worst: soft maximum of the six pose RMSEs, mm and deg.
      chattering: total variation of the commanded torque per second, summed over servos,
        N·m/s.
      excess: mean over steps of Σ_i max(0, |τ_cmd,i| − τ_max)², N²·m².
    """

    worst: jax.Array
    chattering: jax.Array
    excess: jax.Array


def to_params(theta: ArrayLike, base: ASMCParams) -> ASMCParams:
    """The ASMC params of `base` with the `TUNED` ones set to exp θ (θ (7,) or (7, 6))."""
    values = jnp.broadcast_to(jnp.exp(theta).T, (controllers.N_JOINTS, len(TUNED))).T
    terms = {"sliding": base.sliding._asdict(), "adaptive": base.adaptive._asdict()}
    for value, (term, name) in zip(values, TUNED, strict=True):
        terms[term][name] = value
    return ASMCParams(
        controllers.SlidingModeParams(**terms["sliding"]),
        controllers.AdaptivePDParams(**terms["adaptive"]),
    )


def from_params(params: ASMCParams, per_joint: bool) -> jax.Array:
    """θ of `params`: (7, 6) log-values, or (7,) their mean over the joints if shared."""
    theta = jnp.log(jnp.stack([getattr(getattr(params, t), n) for t, n in TUNED]))
    return theta if per_joint else jnp.mean(theta, axis=1)


def metrics(
    rollout: Rollout, desired: Motion, dt: float, temperature: ArrayLike, torque_limit: ArrayLike
) -> Metrics:
    """The `Metrics` of a rollout against its desired motion.

    Args:
      rollout: one closed-loop run.
      desired: its desired `Motion`.
      dt: control step, s.
      temperature: of the worst-axis soft maximum, mm or deg.
      torque_limit: the servo's, N·m.
    """
    error = tracking.pose_errors(rollout.trace.pose, desired.pose)
    rmse = jnp.sqrt(jnp.mean(error**2, axis=0) + 1e-30)
    worst = temperature * jax.nn.logsumexp(rmse / temperature)
    tau, command = rollout.trace.tau, rollout.trace.tau_command
    chattering = jnp.sum(jnp.abs(jnp.diff(tau, axis=0))) / (tau.shape[0] * dt)
    beyond = jnp.maximum(jnp.abs(command) - torque_limit, 0.0)
    return Metrics(worst, chattering, jnp.mean(jnp.sum(beyond**2, axis=1)))


def evaluate(
    theta: ArrayLike,
    base: ASMCParams,
    batch: Batch,
    controller: controllers.Controller,
    weights: Weights,
    dt: float,
    checkpoint_chunk: int | None = None,
) -> Metrics:
    """The `Metrics` (each (S,)) of every training scenario under θ."""
    params = to_params(theta, base)

    def one(plant, scenario, desired, key):
        rollout = closed_loop.closed_loop(
            closed_loop.analytic_plant(plant, unroll_stages=False),
            controller,
            params,
            desired,
            scenario,
            key,
            dt,
            checkpoint_chunk,
        )
        return metrics(rollout, desired, dt, weights.smooth_max, scenario.torque_limit)

    return jax.vmap(one)(*batch)


def loss(
    theta: ArrayLike,
    base: ASMCParams,
    batch: Batch,
    initial: Metrics,
    controller: controllers.Controller,
    weights: Weights,
    dt: float,
    checkpoint_chunk: int | None = None,
    tail: int | None = None,
    constraint: Constraint | None = None,
    multipliers: jax.Array | None = None,
) -> tuple[jax.Array, tuple[jax.Array, Metrics]]:
    """() the loss of θ (module docstring), and its parts: (S,) each scenario's share and the
    scenarios' `Metrics` under θ.

    Args:
      theta: (7,) or (7, 6) log-parameters.
      base: the controller's other parameters.
      batch: the training scenarios.
      initial: their `Metrics` under the initial parameters, (S,) each.
      controller: the ASMC (smooth switching) on the nominal model.
      weights: the loss settings.
      dt: control step, s.
      checkpoint_chunk: see `closed_loop.closed_loop` (reverse mode).
      tail: the loss is the mean of the ``tail`` largest scenario shares (their conditional
        value at risk, CVaR, at level tail / S), so the worst plants weigh and not the typical
        ones; None: the mean of all S.
      constraint: hold chattering as a constraint, in place of the hinge; None: the hinge.
      multipliers: (S,) the constraint's multipliers λ (zeros if None).
    """
    now = evaluate(theta, base, batch, controller, weights, dt, checkpoint_chunk)
    torque = now.excess / batch.scenario.torque_limit**2
    each = now.worst / initial.worst + weights.torque * torque
    if constraint is None:
        hinge = chattering_hinge(now.chattering / initial.chattering, weights.chattering_margin)
        return tail_mean(each + weights.chattering * hinge, tail), (
            each + weights.chattering * hinge,
            now,
        )
    multipliers = jnp.zeros_like(each) if multipliers is None else multipliers
    violation = constraint_violation(now, initial, constraint)
    held = augmented_lagrangian(violation, multipliers, constraint.penalty)
    return tail_mean(each, tail) + held, (each, now)


def augmented_lagrangian(violation: jax.Array, multipliers: jax.Array, penalty: jax.Array):
    """() `mean_s (max(0, λ_s + ρ c_s)² − λ_s²) / 2ρ`, the augmented Lagrangian's term of
    constraints c_s ≤ 0 (S,) with multipliers λ_s (S,) and penalty ρ ()."""
    shifted = jnp.maximum(multipliers + penalty * violation, 0.0)
    return jnp.mean(shifted**2 - multipliers**2) / (2 * penalty)


def constraint_violation(now: Metrics, initial: Metrics, constraint: Constraint) -> jax.Array:
    """(S,) `c_s = chattering / chattering₀ − limit`: positive where scenario s breaks it."""
    return now.chattering / initial.chattering - constraint.limit


def updated_multipliers(
    multipliers: jax.Array, now: Metrics, initial: Metrics, constraint: Constraint
) -> jax.Array:
    """(S,) the multipliers after a step, `max(0, λ + ρ c)` at the step's `Metrics`."""
    violation = constraint_violation(now, initial, constraint)
    return jnp.maximum(multipliers + constraint.penalty * violation, 0.0)


def tail_mean(values: jax.Array, count: int | None) -> jax.Array:
    """() mean of the ``count`` largest of values (S,) (all of them if None); differentiable,
    its gradient that of the mean over those ``count``."""
    if count is None or count >= values.shape[0]:
        return jnp.mean(values)
    return jnp.mean(jax.lax.top_k(values, count)[0])


def chattering_hinge(ratio: ArrayLike, margin: ArrayLike) -> jax.Array:
    """max(0, ratio − margin)²: zero at or below the margin, C¹ at it (any shape)."""
    return jnp.maximum(ratio - margin, 0.0) ** 2


class TuneState(NamedTuple):
    """What the optimisation carries from step to step.

    Attributes:
      theta: the log-parameters.
      opt_state: optax's state.
      step: () int, steps taken.
      initial: the training scenarios' `Metrics` under the initial parameters, (S,) each: the
        loss's reference (`start` measures it).
      multipliers: (S,) the chattering constraint's λ (zeros, and unused, without one).
      best: the tuned log-parameters so far: the evaluated θ of the lowest loss (with a
        constraint, whose multipliers change the loss from step to step, the last evaluated).
      best_loss: () the loss at ``best`` (inf before the first step).
    """

    theta: jax.Array
    opt_state: Any
    step: jax.Array
    initial: Metrics
    multipliers: jax.Array
    best: jax.Array
    best_loss: jax.Array


def schedule(peak: float, steps: int, warmup_steps: int = 0) -> optax.Schedule:
    """adam's rate on θ (natural-log units per step) by step: from a tenth of ``peak`` linearly
    up to it over ``warmup_steps``, then cosine-decayed back to a tenth at ``steps``
    (``warmup_steps`` 0: the cosine from the peak at the first step).

    Raises:
      ValueError: ``warmup_steps`` not below ``steps`` (no step would decay).
    """
    if not 0 <= warmup_steps < max(steps, 1):
        raise ValueError(f"warmup_steps = {warmup_steps}: must be ≥ 0 and < steps = {steps}")
    return optax.warmup_cosine_decay_schedule(
        0.1 * peak, peak, warmup_steps, max(steps, 1), end_value=0.1 * peak
    )


def optimizer(
    learning_rate: float,
    steps: int,
    clip_norm: float,
    fixed: tuple[str, ...] = (),
    warmup_steps: int = 0,
    momentum: float = 0.9,
    epsilon: float = 1e-8,
) -> optax.GradientTransformation:
    """adam on the rate of `schedule` after `clip_by_global_norm`; non-finite steps skipped.

    Args:
      learning_rate: adam's peak rate, on θ.
      steps: optimiser steps (the schedule's length).
      clip_norm: of the gradient's global norm.
      fixed: `TUNED` field names (e.g. ``"switching_gain"``) held at their start: their
        gradient rows are zeroed before the clip, so they never move.
      warmup_steps: of the schedule's linear rise to the peak.
      momentum: adam's β1, the decay of its average of gradients (it averages over about
        1 / (1 − β1) steps).
      epsilon: adam's ε, added to the gradient's root mean square: a parameter whose gradient
        is well below it moves in proportion to the gradient instead of by the rate.
    """
    names = [name for _, name in TUNED]
    unknown = sorted(set(fixed) - set(names))
    if unknown:
        raise ValueError(f"fixed: {', '.join(unknown)} not among {', '.join(names)}")
    free = jnp.asarray([name not in fixed for name in names])

    def hold(updates, params=None):
        return jnp.where(free.reshape(free.shape + (1,) * (updates.ndim - 1)), updates, 0.0)

    chain = optax.chain(
        optax.stateless(hold),
        optax.clip_by_global_norm(clip_norm),
        optax.adam(schedule(learning_rate, steps, warmup_steps), b1=momentum, eps=epsilon),
    )
    return optax.apply_if_finite(chain, max_consecutive_errors=steps + 1)


def init(theta: ArrayLike, opt: optax.GradientTransformation, initial: Metrics) -> TuneState:
    """The `TuneState` before the first step, against the reference `initial`."""
    theta = jnp.asarray(theta)
    multipliers = jnp.zeros_like(initial.worst)
    unseen = jnp.asarray(jnp.inf, theta.dtype)
    return TuneState(theta, opt.init(theta), jnp.asarray(0), initial, multipliers, theta, unseen)


def unit_metrics(scenarios: int, dtype: Any) -> Metrics:
    """`Metrics` of ones, (S,) each: a stand-in reference of the loss (`start`)."""
    return Metrics(*(jnp.ones(scenarios, dtype) for _ in Metrics._fields))


def start(
    step: Callable[[TuneState], tuple[TuneState, dict]],
    theta: ArrayLike,
    opt: optax.GradientTransformation,
    scenarios: int,
) -> TuneState:
    """The `TuneState` before the first step, its reference the training scenarios' `Metrics`
    at θ as one call of `step` measures them (against `unit_metrics`; its update is dropped).

    So a tuning compiles one program, the step's: a separate forward program for the reference
    compiled for 66–87 s on the default batch (2-core CPU, shared), one step runs in 10–16 s.
    """
    _, info = step(init(theta, opt, unit_metrics(scenarios, theta.dtype)))
    return init(theta, opt, info["metrics"])


def make_step(
    loss_of: Callable[..., tuple[jax.Array, tuple[jax.Array, Metrics]]],
    opt: optax.GradientTransformation,
    mode: str = "forward",
    constraint: Constraint | None = None,
) -> Callable[[TuneState], tuple[TuneState, dict]]:
    """One jitted optimiser step: `step(state) -> (state, info)`.

    Args:
      loss_of: (θ, reference `Metrics`) -> (loss, (per-scenario losses, `Metrics` under θ)),
        e.g. `loss` with everything else bound; with a ``constraint``, (θ, reference,
        multipliers (S,)) -> the same.
      opt: the optimiser.
      mode: "forward" (`jax.jacfwd`) or "reverse" (`jax.grad`) differentiation.
      constraint: the chattering constraint `loss_of` holds, whose multipliers each step
        updates (`updated_multipliers`); None: they stay as they are.

    Returns:
      the step; `info` holds `loss` (), `losses` (S,) and `metrics` at the state's θ (before
      the update) and `grad_norm` ().
    """

    def with_aux(theta, initial, multipliers):
        held = () if constraint is None else (multipliers,)
        value, (losses, now) = loss_of(theta, initial, *held)
        return value, (value, losses, now)

    if mode == "forward":
        value_and_grad = jax.jacfwd(with_aux, has_aux=True)
    elif mode == "reverse":
        value_and_grad = jax.grad(with_aux, has_aux=True)
    else:
        raise ValueError(f"gradient mode {mode!r}: forward or reverse")

    @jax.jit
    def step(state: TuneState) -> tuple[TuneState, dict]:
        grad, (value, losses, now) = value_and_grad(state.theta, state.initial, state.multipliers)
        updates, opt_state = opt.update(grad, state.opt_state, state.theta)
        theta = optax.apply_updates(state.theta, updates)
        multipliers, better = state.multipliers, value < state.best_loss
        if constraint is not None:
            multipliers = updated_multipliers(multipliers, now, state.initial, constraint)
            better = jnp.asarray(True)
        best = jnp.where(better, state.theta, state.best)
        info = {
            "loss": value,
            "losses": losses,
            "metrics": now,
            "grad_norm": optax.tree.norm(grad),
        }
        best_loss = jnp.where(better, value, state.best_loss)
        held = (state.initial, multipliers, best, best_loss)
        return TuneState(theta, opt_state, state.step + 1, *held), info

    return step
