"""Levenberg–Marquardt for a least-squares problem of global and per-block parameters.

The residuals come in blocks `r_w(z, s_w)` (w = 1 … W): each depends on the global parameters
`z` (n,) and on its own block's local ones `s_w` (k,) only — as multiple shooting's windows
depend on the plant's parameters and on their own initial state. The Jacobian is therefore
`[A | blockdiag(B_w)]`; `linearise` gets it in one forward-mode pass of n + k tangents (the
same shift δ (k,) of every block's `s_w` gives each block its own `B_w`), and the damped normal
equations are solved by eliminating the blocks (the Schur complement, as bundle adjustment
does):

    (V − Σ_w W_w U_w⁻¹ W_wᵀ) δz = −(g_z − Σ_w W_w U_w⁻¹ g_w),   δs_w = −U_w⁻¹ (g_w + W_wᵀ δz),

with `U_w = B_wᵀB_w`, `V = Σ A_wᵀA_w`, `W_w = A_wᵀB_w` (each plus Marquardt's λ·diag) and
`g = Jᵀr`. `z` is boxed: a coordinate at a bound whose gradient points out is held for the
step, and steps are clipped to the box. λ falls by 3 after a step that lowers the cost and
rises by a growing factor (2, 4, 8, …) until one does (Madsen, Nielsen & Tingleff, *Methods for
non-linear least squares problems*, 2004, §3.2). `instrumental_variables` solves `Zᵀ r = 0`
instead, Z the Jacobian on an instrument's data, by the same eliminated steps with Z in Jᵀ's
place; `information` is either estimate's Gauss–Newton matrix, for its covariance.
"""

from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

__all__ = [
    "Linearisation",
    "Solution",
    "information",
    "instrumental_variables",
    "levenberg_marquardt",
    "linearise",
    "reduced_normal",
]

# (z (n,), s (W, k), data) -> residuals (W, m): block w depends on z and s[w] only; `data` a
# pytree of arrays (the measurements), an argument of the compiled programs, not a constant.
BlockResiduals = Callable[[jax.Array, jax.Array, Any], jax.Array]


class Linearisation(NamedTuple):
    """The residuals and their Jacobian at a point.

    Attributes:
      residuals: (W, m).
      global_jacobian: (W, m, n) ∂r_w/∂z.
      local_jacobian: (W, m, k) ∂r_w/∂s_w.
    """

    residuals: jax.Array
    global_jacobian: jax.Array
    local_jacobian: jax.Array


def linearise(residuals: BlockResiduals, z: jax.Array, s: jax.Array, data: Any) -> Linearisation:
    """The residuals at (z, s) and their Jacobian, by one `jax.jacfwd` over (z, δ) with δ (k,)
    added to every block's local parameters."""
    shifted = lambda z, delta: residuals(z, s + delta[None], data)
    zero = jnp.zeros(s.shape[-1], s.dtype)
    r = residuals(z, s, data)
    global_jacobian, local_jacobian = jax.jacfwd(shifted, argnums=(0, 1))(z, zero)
    flat = lambda j: j.reshape(r.shape[0], -1, j.shape[-1])
    return Linearisation(r.reshape(r.shape[0], -1), flat(global_jacobian), flat(local_jacobian))


def reduced_normal(lin: Linearisation, damping: jax.Array = 0.0, instrument=None):
    """The block-eliminated normal equations of `lin`, damped by `damping` × their diagonals.

    Args:
      lin: the residuals r and their Jacobian J = [A | blockdiag(B_w)] at a point.
      damping: Marquardt's λ, relative to the equations' diagonals.
      instrument: a `Linearisation` whose Jacobian Z = [Z_A | blockdiag(Z_Bw)] takes Jᵀ's
        place on the left, `Zᵀ J δ = −Zᵀ r` (instrumental variables); None for J itself.

    Returns:
      (reduced matrix (n, n), reduced gradient (n,), a function δz -> δs (W, k)); the matrix
      is symmetric only without an instrument.
    """
    a, b, r = lin.global_jacobian, lin.local_jacobian, lin.residuals
    za, zb = (
        (a, b) if instrument is None else (instrument.global_jacobian, instrument.local_jacobian)
    )
    u = jnp.einsum("wmi,wmj->wij", zb, b)
    u = u + damping * jax.vmap(jnp.diag)(jnp.diagonal(u, axis1=1, axis2=2))
    v = jnp.einsum("wmi,wmj->ij", za, a)
    v = v + damping * jnp.diag(jnp.diagonal(v))
    w = jnp.einsum("wmi,wmj->wij", za, b)  # (W, n, k) Z_Aᵀ B
    w_local = jnp.einsum("wmi,wmj->wij", zb, a)  # (W, k, n) Z_Bᵀ A
    g_z, g_s = jnp.einsum("wmi,wm->i", za, r), jnp.einsum("wmi,wm->wi", zb, r)
    u_inv_w = jnp.linalg.solve(u, w_local)  # (W, k, n)
    u_inv_g = jnp.linalg.solve(u, g_s[..., None])[..., 0]  # (W, k)
    reduced = v - jnp.einsum("wik,wkj->ij", w, u_inv_w)
    gradient = g_z - jnp.einsum("wik,wk->i", w, u_inv_g)
    local_step = lambda dz: -(u_inv_g + jnp.einsum("wkn,n->wk", u_inv_w, dz))
    return reduced, gradient, local_step


def information(lin: Linearisation, instrument: Linearisation | None = None) -> jax.Array:
    """(n, n) the Gauss–Newton matrix of z, the blocks eliminated: z's covariance is the
    residuals' variance times its inverse.

    Least squares' is `reduced_normal`'s matrix R. Instrumental variables' (Z in place of J,
    `reduced_normal`) is `Rᵀ (ẐᵀẐ)⁻¹ R`, where `Ẑ_w = Z_Aw − Z_Bw U_w⁻ᵀ W_wᵀ` are the
    instruments with what the blocks' own parameters absorb taken out, as z's covariance is
    `σ² R⁻¹ ẐᵀẐ R⁻ᵀ` (Söderström & Stoica 1989, §8.2); with Z = J it is R again.
    """
    reduced, _, _ = reduced_normal(lin, 0.0, instrument)
    if instrument is None:
        return reduced
    za, zb = instrument.global_jacobian, instrument.local_jacobian
    u = jnp.einsum("wmi,wmj->wij", zb, lin.local_jacobian)  # (W, k, k) Z_Bᵀ B
    w = jnp.einsum("wmi,wmj->wij", za, lin.local_jacobian)  # (W, n, k) Z_Aᵀ B
    absorbed = jnp.linalg.solve(jnp.swapaxes(u, 1, 2), jnp.swapaxes(w, 1, 2))  # (W, k, n)
    projected = za - jnp.einsum("wmk,wkn->wmn", zb, absorbed)
    gram = jnp.einsum("wmi,wmj->ij", projected, projected)
    matrix = reduced.T @ jnp.linalg.solve(gram, reduced)
    return 0.5 * (matrix + matrix.T)


def _step(lin: Linearisation, damping, z, lower, upper, instrument=None):
    """The damped step (δz, δs) from `lin` (and `instrument`, `reduced_normal`'s),
    coordinates at a bound pushed outward held."""
    reduced, gradient, local_step = reduced_normal(lin, damping, instrument)
    held = ((z <= lower) & (gradient > 0)) | ((z >= upper) & (gradient < 0))
    eye = jnp.eye(z.shape[0], dtype=z.dtype)
    reduced = jnp.where(held[:, None] | held[None, :], eye * jnp.max(jnp.diag(reduced)), reduced)
    dz = -jnp.linalg.solve(reduced, jnp.where(held, 0.0, gradient))
    dz = jnp.clip(z + dz, lower, upper) - z
    return dz, local_step(dz)


class Solution(NamedTuple):
    """Where Levenberg–Marquardt stopped.

    Attributes:
      z: (n,) global parameters; s: (W, k) local ones.
      cost: () ½|r|² there.
      iterations: linearisations made.
      costs: the cost after each accepted step, the first the starting one.
      linearisation: the `Linearisation` at (z, s).
    """

    z: np.ndarray
    s: np.ndarray
    cost: float
    iterations: int
    costs: tuple[float, ...]
    linearisation: Linearisation


def levenberg_marquardt(
    residuals: BlockResiduals,
    z: jax.Array,
    s: jax.Array,
    lower: np.ndarray,
    upper: np.ndarray,
    data: Any,
    *,
    iterations: int = 30,
    tolerance: float = 1e-9,
    damping: float = 1e-3,
    on_iteration: Callable[[int, float], None] | None = None,
) -> Solution:
    """Minimise ½|r(z, s, data)|² over z in [lower, upper] and free s.

    Args:
      residuals: the block residuals (traceable; jitted here).
      z: (n,) start of the global parameters, inside the bounds.
      s: (W, k) start of the local ones.
      lower, upper: (n,) bounds of z.
      data: the residuals' data argument.
      iterations: most linearisations.
      tolerance: stop when an accepted step lowers the cost by less than this fraction.
      damping: Marquardt's λ to start with, relative to the normal equations' diagonal.
      on_iteration: called with (iteration, cost) after each linearisation.
    """
    lower, upper = jnp.asarray(lower, z.dtype), jnp.asarray(upper, z.dtype)
    cost_of = jax.jit(lambda z, s, data: 0.5 * jnp.sum(residuals(z, s, data) ** 2))
    linear = jax.jit(lambda z, s, data: linearise(residuals, z, s, data))
    step = jax.jit(_step)
    z = jnp.clip(z, lower, upper)
    cost, costs, factor, done = float(cost_of(z, s, data)), [], 2.0, 0
    costs.append(cost)
    for done in range(1, iterations + 1):
        lin = linear(z, s, data)
        if on_iteration is not None:
            on_iteration(done, cost)
        for _ in range(12):  # raise λ until a step lowers the cost
            dz, ds = step(lin, damping, z, lower, upper)
            new_cost = float(cost_of(z + dz, s + ds, data))
            if np.isfinite(new_cost) and new_cost < cost:
                break
            damping, factor = damping * factor, factor * 2
        else:
            break
        z, s, gain = z + dz, s + ds, (cost - new_cost) / cost
        cost, factor = new_cost, 2.0
        damping = max(damping / 3, 1e-12)
        costs.append(cost)
        if gain < tolerance:
            break
    lin = linear(z, s, data)
    return Solution(np.asarray(z), np.asarray(s), cost, done, tuple(costs), lin)


def instrumental_variables(
    residuals: BlockResiduals,
    z: jax.Array,
    s: jax.Array,
    lower: np.ndarray,
    upper: np.ndarray,
    data: Any,
    instrument_data: Any,
    *,
    iterations: int = 10,
    tolerance: float = 1e-4,
) -> tuple[Solution, Linearisation]:
    """Solve `Zᵀ r(z, s, data) = 0` for z in [lower, upper] and s by Gauss–Newton steps
    `Zᵀ J δ = −Zᵀ r` (the blocks eliminated, `reduced_normal`), Z the Jacobian of the same
    residuals on `instrument_data`.

    Least squares solves `Jᵀ r = 0`, biased where J depends on the data's errors (the
    torques of a closed loop answer its encoders' errors); Z, of data free of those errors
    but like them (the reference's torques), is not correlated with them (instrumental
    variables: Söderström & Stoica, *System identification*, 1989, §8). Not a minimisation:
    every step is taken, from a start near the solution (the least-squares fit).

    Args:
      residuals: the block residuals (traceable; jitted here).
      z: (n,) start of the global parameters, inside the bounds; s: (W, k) of the local ones.
      lower, upper: (n,) bounds of z.
      data: the residuals' data argument; instrument_data: the instrument's, of its form.
      iterations: most steps.
      tolerance: stop when no coordinate moves by more than this fraction of its span.

    Returns:
      the `Solution` there (its `linearisation` of `data`, its `costs` ½|r|² before each step
      and at the end) and the instrument's `Linearisation` there (for `information`).
    """
    lower, upper = jnp.asarray(lower, z.dtype), jnp.asarray(upper, z.dtype)
    linear = jax.jit(lambda z, s, data: linearise(residuals, z, s, data))
    step = jax.jit(lambda lin, instrument, z: _step(lin, 0.0, z, lower, upper, instrument))
    z, span = jnp.clip(z, lower, upper), upper - lower
    lin, costs = linear(z, s, data), []
    for _ in range(iterations):
        costs.append(0.5 * float(jnp.sum(lin.residuals**2)))
        dz, ds = step(lin, linear(z, s, instrument_data), z)
        z, s = z + dz, s + ds
        lin = linear(z, s, data)
        if not float(jnp.max(jnp.abs(dz) / span)) > tolerance:
            break
    cost = 0.5 * float(jnp.sum(lin.residuals**2))
    solution = Solution(np.asarray(z), np.asarray(s), cost, len(costs), (*costs, cost), lin)
    return solution, linear(z, s, instrument_data)
