"""Clamped B-splines in pure JAX, differentiable in control points and knots (SPEC §4).

A spline of degree ``p`` with ``n`` control points ``ctrl (n, d)`` lives on a knot vector
``knots (n + p + 1,)`` (non-decreasing; clamped means the first and last ``p + 1`` knots
coincide, so the curve starts at ``ctrl[0]`` and ends at ``ctrl[-1]``). Knots carry the
unit of the curve parameter (here time, s); control points carry the unit of the curve.

Everything is written for one spline and one parameter value with fixed-size arrays, so
callers ``jax.vmap`` over times and over batches of splines, ``jax.jit`` anything, and
``jax.grad`` reaches both the control points and the knots (the motion time intervals are
decision variables of the planner). Gradients with respect to knots are exact wherever
``t`` is not itself a knot.

A point is evaluated by de Boor's algorithm (`evaluate`); derivatives are exact B-splines
of one degree less on the derived control points (thesis Eq. 3-16/3-17). Many points are
sampled from each knot span's polynomial (`span_polynomials`, from the Cox–de Boor basis at
the span starts, all spans and degrees in one dense recursion without gathers): at any
instants (`sample`, a sum over the power basis), or at offsets laid out span by span
(`sample_spans`, Horner's rule).
"""

import dataclasses
from collections.abc import Sequence

import jax
import jax.numpy as jnp
from jaxtyping import Array, ArrayLike, Float

from hexjax.runtime.pytree import register_dataclass


def _span(knots: ArrayLike, n_ctrl: int, degree: int, t: ArrayLike) -> jax.Array:
    """Index ``k`` with ``knots[k] <= t < knots[k + 1]``, clipped to ``[degree, n_ctrl - 1]``.

    The clip makes ``t == knots[-1]`` use the last non-empty span, so a clamped spline
    returns its last control point there.
    """
    k = jnp.searchsorted(knots, t, side="right", method="compare_all") - 1
    return jnp.clip(k, degree, n_ctrl - 1)


def _safe_ratio(numerator: ArrayLike, denominator: ArrayLike) -> jax.Array:
    """``numerator / denominator``, and 0 where the denominator is 0, with finite gradients."""
    nonzero = denominator != 0
    return jnp.where(nonzero, numerator / jnp.where(nonzero, denominator, 1.0), 0.0)


def evaluate(
    knots: Float[ArrayLike, " m"],
    ctrl: Float[ArrayLike, "n d"],
    degree: int,
    t: Float[ArrayLike, ""],
) -> Float[Array, " d"]:
    """Point of a B-spline at one parameter value (de Boor's algorithm).

    Args:
      knots: (n + degree + 1,) non-decreasing knot vector, s.
      ctrl: (n, d) control points.
      degree: spline degree p >= 0 (static).
      t: () parameter value, s. Values outside ``[knots[degree], knots[n]]`` are clamped
        to that interval, so a clamped spline holds its end points.

    Returns:
      (d,) point of the curve, in the unit of ``ctrl``.
    """
    n_ctrl = ctrl.shape[0]
    if knots.shape != (n_ctrl + degree + 1,):
        raise ValueError(f"{knots.shape} knots do not fit {n_ctrl} points of degree {degree}")
    t = jnp.clip(t, knots[degree], knots[n_ctrl])
    k = _span(knots, n_ctrl, degree, t)
    points = jax.lax.dynamic_slice_in_dim(ctrl, k - degree, degree + 1)
    for r in range(1, degree + 1):
        # points[m] for m = 0 .. degree - r blends control points k - degree + r + m - 1 and
        # k - degree + r + m over knots u_i .. u_{i + degree + 1 - r}, i = k - degree + r + m.
        left = jax.lax.dynamic_slice_in_dim(knots, k - degree + r, degree + 1 - r)
        right = jax.lax.dynamic_slice_in_dim(knots, k + 1, degree + 1 - r)
        alpha = _safe_ratio(t - left, right - left)[:, None]
        points = (1.0 - alpha) * points[:-1] + alpha * points[1:]
    return points[0]


def derivative(knots: ArrayLike, ctrl: ArrayLike, degree: int) -> tuple[jax.Array, jax.Array]:
    """Derivative of a B-spline as a B-spline of one degree less (thesis Eq. 3-16/3-17).

    ``Q_i = p (P_{i+1} - P_i) / (u_{i+p+1} - u_{i+1})`` on the knots without the first and
    last one. A zero-length denominator (``p + 1`` repeated knots) gives ``Q_i = 0``.

    Args:
      knots: (n + degree + 1,) knot vector, s.
      ctrl: (n, d) control points.
      degree: spline degree p >= 1 (static).

    Returns:
      ``(knots', ctrl')``: (n + degree - 1,) knots and (n - 1, d) control points, in the
      unit of ``ctrl`` per s; the derivative has degree ``degree - 1``.
    """
    if degree < 1:
        raise ValueError("a spline of degree 0 has no spline derivative")
    spans = knots[degree + 1 : -1] - knots[1 : -degree - 1]
    ctrl_diff = degree * (ctrl[1:] - ctrl[:-1])
    return knots[1:-1], _safe_ratio(ctrl_diff, spans[:, None])


@register_dataclass
@dataclasses.dataclass(frozen=True)
class BSpline:
    """A B-spline as a pytree; ``degree`` is static metadata.

    Attributes:
      knots: (n + degree + 1,) non-decreasing knot vector, s.
      ctrl: (n, d) control points.
      degree: spline degree.
    """

    knots: Float[ArrayLike, " m"]
    ctrl: Float[ArrayLike, "n d"]
    degree: int = dataclasses.field(metadata=dict(static=True))

    def value(self, t: ArrayLike) -> jax.Array:
        """(d,) point at the parameter value ``t`` () s; see `evaluate`."""
        return evaluate(self.knots, self.ctrl, self.degree, t)

    def derivative(self) -> "BSpline":
        """The derivative spline, of degree ``degree - 1``; see `derivative`."""
        knots, ctrl = derivative(self.knots, self.ctrl, self.degree)
        return BSpline(knots, ctrl, self.degree - 1)


def _basis(knots: ArrayLike, n_ctrl: int, degree: int, t: ArrayLike) -> list[jax.Array]:
    """Every B-spline basis function of degree 0 … ``degree`` at the instants ``t``.

    The Cox–de Boor recursion on the whole knot vector at once: a one-hot span indicator (the
    span of `_span`, so values are one-sided from the right), then
    ``N_{i,r} = a_{i,r} N_{i,r−1} + (1 − a_{i+1,r}) N_{i+1,r−1}`` with
    ``a_{i,r} = (t − u_i) / (u_{i+r} − u_i)`` (0 over an empty support, where ``N_{i,r−1}`` is
    0 too). Dense arithmetic on (M, m) arrays: no gathers, so reverse mode is dense too.

    Args:
      knots: (m,) = (n + degree + 1,) knot vector, s.
      n_ctrl: n, the control points (static).
      degree: p (static).
      t: (M,) instants, s, within ``[knots[degree], knots[n]]``.

    Returns:
      ``levels[r]`` (M, m − 1 − r): ``N_{i,r}(t)`` for i = 0 … m − 2 − r, r = 0 … p.
    """
    span = _span(knots, n_ctrl, degree, t)
    basis = (jnp.arange(knots.size - 1)[None, :] == span[:, None]).astype(knots.dtype)
    levels = [basis]
    for r in range(1, degree + 1):
        a = _safe_ratio(t[:, None] - knots[None, :-r], (knots[r:] - knots[:-r])[None, :])
        basis = a[:, :-1] * basis[:, :-1] + (1.0 - a[:, 1:]) * basis[:, 1:]
        levels.append(basis)
    return levels


def span_polynomials(spline: BSpline) -> tuple[jax.Array, jax.Array]:
    """The spline as a polynomial on each knot span, in Taylor form about the span's start.

    On span ``k`` (``knots[k] <= t < knots[k + 1]``, k = degree … n − 1) the spline is
    ``Σ_j c[k, j] (t − knots[k])^j`` with ``c[k, j] = s^(j)(knots[k]) / j!``, the one-sided
    derivatives: the j-th derivative spline (degree p − j, on ``knots[j : m − j]``) has the
    basis ``N_{i+j, p−j}`` of the spline's own knots, so one `_basis` recursion at the span
    starts gives every order (exact).

    Args:
      spline: degree p, (n, d) control points.

    Returns:
      ``(starts, coefficients)``: (n − p,) span starts, s, and (n − p, p + 1, d) coefficients,
      in the unit of ``ctrl`` per s^j.
    """
    degree, n_ctrl = spline.degree, spline.ctrl.shape[0]
    starts = spline.knots[degree:n_ctrl]
    levels = _basis(spline.knots, n_ctrl, degree, starts)
    knots, ctrl, factorial, coefficients = spline.knots, spline.ctrl, 1.0, []
    for j in range(degree + 1):
        basis = levels[degree - j][:, j : j + ctrl.shape[0]]  # (n − p, n − j)
        # A matrix product, not a sum of products: XLA ordered that reduction differently in
        # a sweep on 1 and on 8 devices (rows unequal in their last digits), the product not.
        value = jnp.matmul(basis, ctrl, precision=jax.lax.Precision.HIGHEST)
        coefficients.append(value / factorial)
        if j < degree:
            knots, ctrl = derivative(knots, ctrl, degree - j)
            factorial *= j + 1
    return starts, jnp.stack(coefficients, axis=1)


def _horner(
    coefficients: ArrayLike | Sequence[ArrayLike], h: ArrayLike
) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Value, first and second derivative of ``Σ_j c_j h^j`` by Horner's rule.

    ``coefficients[j]`` is c_j; every c_j broadcasts against ``h``, and so do the results.
    """
    value = coefficients[-1]
    first = second = jnp.zeros_like(value)
    for c in coefficients[-2::-1]:
        second = second * h + 2 * first
        first = first * h + value
        value = value * h + c
    return value, first, second


def _power_basis(h: ArrayLike, degree: int) -> jax.Array:
    """(3, p + 1, ...) ``h^j`` and its first two derivatives ``j h^(j−1)``, ``j (j−1) h^(j−2)``,
    j = 0 … p, at offsets h (...), s^(j−k): ``Σ_j c_j basis[k, j]`` is the k-th derivative of
    ``Σ_j c_j h^j``."""
    powers = [jnp.ones_like(h)]
    for _ in range(degree):
        powers.append(powers[-1] * h)
    zero = jnp.zeros_like(h)
    rows = (
        powers,
        [zero] + [j * powers[j - 1] for j in range(1, degree + 1)],
        [zero, zero] + [j * (j - 1) * powers[j - 2] for j in range(2, degree + 1)],
    )
    return jnp.stack([jnp.stack(row) for row in rows])


def sample(
    spline: BSpline, ts: Float[ArrayLike, " N"]
) -> tuple[Float[Array, "N d"], Float[Array, "N d"], Float[Array, "N d"]]:
    """Value, first and second derivative of a spline of degree >= 2 at many times.

    The `span_polynomials` of each sample's span, summed over the power basis of its offset
    (`_power_basis`): the basis is built once per span instead of once per sample, and each
    sample costs a few multiply-adds. A sum over the coefficients (one reduction, whose
    (3, d, N) result goes to memory once) rather than Horner's chain, which XLA recomputed in
    every consumer of the pose from the selected (p + 1, d, N) coefficients.

    Args:
      spline: spline of degree >= 2 with (n, d) control points.
      ts: (N,) parameter values, s; clamped to the spline's interval.

    Returns:
      ``(values, first, second)``, each (N, d): the curve, its derivative per s and its
      second derivative per s².
    """
    degree, n_ctrl = spline.degree, spline.ctrl.shape[0]
    if degree < 2:
        raise ValueError(f"sampling needs a second derivative, not degree {degree}")
    starts, coefficients = span_polynomials(spline)
    ts = jnp.clip(ts, spline.knots[degree], spline.knots[n_ctrl])
    # Each sample's span by a chain of selects, not a gather (which XLA:CPU runs per
    # element); samples along the last axis, so that Horner's rule is elementwise over them.
    span = _span(spline.knots, n_ctrl, degree, ts) - degree
    c, start = coefficients[0, ..., None], starts[0]
    for k in range(1, starts.size):
        c = jnp.where((span >= k)[None, None], coefficients[k, ..., None], c)  # (p + 1, d, N)
        start = jnp.where(span >= k, starts[k], start)
    value, first, second = jnp.sum(_power_basis(ts - start, degree)[:, :, None] * c[None], axis=1)
    return value.T, first.T, second.T


def sample_spans(
    spline: BSpline, offsets: Float[ArrayLike, "k M"]
) -> tuple[Float[Array, "k M d"], Float[Array, "k M d"], Float[Array, "k M d"]]:
    """Value, first and second derivative of a spline of degree >= 2 at offsets into each span.

    Where the caller knows each instant's span (quadrature nodes on the knot spans), Horner's
    rule on that span's polynomial, without `sample`'s search and selects.

    Args:
      spline: spline of degree p >= 2 with (n, d) control points: n − p knot spans.
      offsets: (n − p, M) instants as offsets from their span's start, s (row k: span
        ``degree + k``; within the span, or the polynomial is extrapolated).

    Returns:
      ``(values, first, second)``, each (n − p, M, d), as `sample`.
    """
    if spline.degree < 2:
        raise ValueError(f"sampling needs a second derivative, not degree {spline.degree}")
    _, coefficients = span_polynomials(spline)  # (n − p, p + 1, d)
    c = [coefficients[:, j, :, None] for j in range(spline.degree + 1)]  # (n − p, d, 1)
    value, first, second = _horner(c, offsets[:, None, :])
    return tuple(jnp.swapaxes(x, 1, 2) for x in (value, first, second))
