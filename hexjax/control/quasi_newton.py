"""BFGS with a backtracking line search, one loss evaluation a step, as an optax transformation.

A tuning step evaluates the loss and its gradient at one point θ (a closed-loop rollout of
every training scenario) and moves θ; `bfgs` keeps that shape, so that a step is one
evaluation whatever the line search does. Its state holds the last *accepted* point x, its
loss f, gradient g, the inverse-Hessian estimate H and the search direction p = −H g; the
point a step is handed is the trial x + α p, and

- if the trial's loss is finite and decreases enough (Armijo: f(x + αp) ≤ f + c₁ α gᵀp),
  it is accepted: H takes the BFGS update of s = αp, y = g(x + αp) − g (skipped where the
  curvature sᵀy is not positive, so H stays positive definite), the next direction is
  p = −H g of the new point, capped at ``max_step`` in the Euclidean norm, and the next
  trial is the full step α = 1;
- otherwise α shrinks to the minimiser of the quadratic through f, gᵀp and the trial's loss,
  kept within [0.1, 0.5] α (0.1 α where the trial's loss is not finite), and the next trial
  is x + α p.

The first evaluation is always accepted; its direction is the gradient scaled to the length
``first_step``, and H is rescaled to sᵀy / yᵀy · I before its first update (Nocedal & Wright,
*Numerical Optimization*, 2nd ed., eqs. 6.17 and 6.20). The accepted losses never rise, so
the accepted point is the best evaluated. The loss must be the same function at every step
(no multipliers that move).
"""

from typing import NamedTuple

import jax
import jax.numpy as jnp
import optax

__all__ = ["BFGSState", "accepted", "bfgs"]

ARMIJO = 1e-4  # c₁ of the sufficient-decrease test
SHRINK = (0.1, 0.5)  # the backtracked α's bounds, × the rejected α


class BFGSState(NamedTuple):
    """`bfgs`'s state; n the parameters' size (the array flattened).

    Attributes:
      point: (n,) the last accepted point x.
      value: () its loss f (inf before the first evaluation).
      grad: (n,) its gradient g.
      inverse_hessian: (n, n) H.
      direction: (n,) p, the search direction from x.
      step: () α of the trial handed out.
      updates: () int, BFGS updates H has taken.
    """

    point: jax.Array
    value: jax.Array
    grad: jax.Array
    inverse_hessian: jax.Array
    direction: jax.Array
    step: jax.Array
    updates: jax.Array


def accepted(state: BFGSState, like: jax.Array) -> jax.Array:
    """The last accepted point of a `bfgs` state, shaped as ``like``."""
    return state.point.reshape(like.shape)


def bfgs(first_step: float, max_step: float) -> optax.GradientTransformationExtraArgs:
    """The transformation (module docstring); its ``update`` needs the loss as ``value=``.

    Args:
      first_step: length of the first step, along the negative gradient (the parameters'
        units; natural-log units for the tuner's θ).
      max_step: the longest step ‖p‖ a direction may take.

    Returns:
      an optax transformation over one array of parameters (any shape): updates that move
      the parameters to the next trial point.
    """

    def init(params):
        n = params.size
        zeros = jnp.zeros(n, params.dtype)
        return BFGSState(
            point=params.ravel(),
            value=jnp.asarray(jnp.inf, params.dtype),
            grad=zeros,
            inverse_hessian=jnp.eye(n, dtype=params.dtype),
            direction=zeros,
            step=jnp.asarray(1.0, params.dtype),
            updates=jnp.asarray(0),
        )

    def update(grads, state, params, *, value, **extra):
        del extra
        x, g = params.ravel(), grads.ravel()
        slope = state.grad @ state.direction
        finite = jnp.isfinite(value) & jnp.all(jnp.isfinite(g))
        first = ~jnp.isfinite(state.value)
        decreased = value <= state.value + ARMIJO * state.step * slope
        ok = finite & (first | decreased)
        taken = _accept(state, x, g, value, first, first_step, max_step)
        kept = _backtrack(state, value, slope, finite)
        new = jax.tree.map(lambda a, b: jnp.where(ok, a, b), taken, kept)
        trial = new.point + new.step * new.direction
        return (trial - x).reshape(params.shape), new

    return optax.GradientTransformationExtraArgs(init, update)


def _accept(state, x, g, value, first, first_step, max_step) -> BFGSState:
    """The state once the trial x (gradient g (n,), loss value ()) is accepted."""
    s, y = x - state.point, g - state.grad
    curvature = s @ y
    positive = (~first) & (curvature > 1e-12 * jnp.linalg.norm(s) * jnp.linalg.norm(y))
    scale = jnp.where(state.updates == 0, curvature / jnp.maximum(y @ y, 1e-300), 1.0)
    inverse = _bfgs_update(scale * state.inverse_hessian, s, y)
    inverse = jnp.where(positive, inverse, state.inverse_hessian)
    norm = jnp.linalg.norm(g)
    direction = jnp.where(first, -first_step * g / jnp.maximum(norm, 1e-300), -inverse @ g)
    length = jnp.linalg.norm(direction)
    direction = direction * jnp.minimum(1.0, max_step / jnp.maximum(length, 1e-300))
    return BFGSState(
        point=x,
        value=jnp.asarray(value, x.dtype),
        grad=g,
        inverse_hessian=inverse,
        direction=direction,
        step=jnp.ones_like(state.step),
        updates=state.updates + positive,
    )


def _bfgs_update(inverse: jax.Array, s: jax.Array, y: jax.Array) -> jax.Array:
    """(n, n) H⁺ = (I − ρ s yᵀ) H (I − ρ y sᵀ) + ρ s sᵀ, ρ = 1 / sᵀy (N&W eq. 6.17)."""
    rho = 1.0 / (s @ y)
    left = jnp.eye(s.shape[0], dtype=s.dtype) - rho * jnp.outer(s, y)
    return left @ inverse @ left.T + rho * jnp.outer(s, s)


def _backtrack(state: BFGSState, value, slope, finite) -> BFGSState:
    """The state once the trial is rejected: the same point and direction, a shorter α."""
    alpha, rise = state.step, value - state.value - slope * state.step
    quadratic = -slope * alpha**2 / (2 * jnp.where(rise > 0, rise, 1.0))
    low, high = SHRINK[0] * alpha, SHRINK[1] * alpha
    shorter = jnp.where(finite & (rise > 0), jnp.clip(quadratic, low, high), low)
    return state._replace(step=shorter)
