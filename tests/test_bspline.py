"""B-splines against scipy's, finite differences, and the clamped rest conditions (SPEC §4)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.interpolate import BSpline as ScipyBSpline

from hexjax.planning import bspline

VALUE_RTOL = 1e-12  # float64 de Boor against scipy's Cox-de Boor
FD_STEP = 1e-6  # s, central finite differences
FD_RTOL = 1e-6
N_CTRL = 9
DIM = 3


def random_spline(seed: int, degree: int, repeated: bool = True) -> bspline.BSpline:
    """Clamped spline on [0, T] with random interior knots (one of them doubled, if
    ``repeated``)."""
    rng = np.random.default_rng(seed)
    n_interior = N_CTRL - degree - 1
    interior = np.sort(rng.uniform(0.1, 2.9, n_interior))
    if repeated:  # the derivative guards must hold
        interior[-1] = interior[-2]
    knots = np.concatenate([np.zeros(degree + 1), interior, np.full(degree + 1, 3.0)])
    ctrl = rng.normal(size=(N_CTRL, DIM))
    return bspline.BSpline(jnp.asarray(knots), jnp.asarray(ctrl), degree)


def sample_times(spline: bspline.BSpline, n: int = 101) -> jax.Array:
    return jnp.linspace(spline.knots[0], spline.knots[-1], n)


@pytest.mark.parametrize("degree", [3, 4, 5])
def test_value_and_derivatives_match_scipy(degree):
    spline = random_spline(degree, degree)
    ts = sample_times(spline)
    reference = ScipyBSpline(np.asarray(spline.knots), np.asarray(spline.ctrl), degree)
    values, first, second = jax.jit(bspline.sample)(spline, ts)
    for order, ours in enumerate((values, first, second)):
        expected = reference.derivative(order)(np.asarray(ts)) if order else reference(ts)
        scale = np.max(np.abs(expected))
        assert_allclose(
            ours, expected, rtol=0, atol=VALUE_RTOL * scale, err_msg=f"derivative {order}"
        )


@pytest.mark.parametrize("degree", [3, 5])
def test_samples_on_spans_match_scipy(degree):
    spline = random_spline(20 + degree, degree)
    starts = spline.knots[degree:N_CTRL]
    lengths = spline.knots[degree + 1 : N_CTRL + 1] - starts  # one of them 0: a repeated knot
    fractions = jnp.asarray([0.0, 0.13, 0.5, 0.91])
    offsets = lengths[:, None] * fractions[None, :]
    reference = ScipyBSpline(np.asarray(spline.knots), np.asarray(spline.ctrl), degree)
    ts = np.asarray(starts[:, None] + offsets).ravel()
    for order, ours in enumerate(jax.jit(bspline.sample_spans)(spline, offsets)):
        expected = reference.derivative(order)(ts) if order else reference(ts)
        assert_allclose(
            np.asarray(ours).reshape(ts.size, DIM),
            expected,
            rtol=0,
            atol=VALUE_RTOL * np.max(np.abs(expected)),
            err_msg=f"derivative {order}",
        )


def test_sampling_gradient_with_respect_to_knots_matches_finite_differences():
    """The planner differentiates `sample` and `sample_spans` in the knots (its intervals,
    never 0: a span of length 0 would have to open under the finite difference, where the
    spans' Taylor coefficients grow like its inverse powers)."""
    spline = random_spline(4, 5, repeated=False)
    ts = jnp.asarray([0.31, 1.234, 2.71])  # no knot within FD_STEP: spans do not change
    fractions = jnp.asarray([0.05, 0.6])  # of each span, as the quadrature nodes
    weights = jnp.asarray([1.0, -2.0, 0.5])

    def loss(knots):
        moved = bspline.BSpline(knots, spline.ctrl, spline.degree)
        at_times = bspline.sample(moved, ts)
        lengths = knots[6 : N_CTRL + 1] - knots[5:N_CTRL]
        on_spans = bspline.sample_spans(moved, lengths[:, None] * fractions[None, :])
        return sum(jnp.sum(x @ weights) for x in (*at_times, *on_spans))

    grad = jax.jit(jax.grad(loss))(spline.knots)
    step = 1e-6
    difference = jax.jit(
        jax.vmap(lambda e: loss(spline.knots + step * e) - loss(spline.knots - step * e))
    )
    central = difference(jnp.eye(spline.knots.shape[0])) / (2 * step)
    assert bool(jnp.all(jnp.isfinite(grad))), "finite gradient despite repeated knots"
    assert_allclose(grad, central, rtol=1e-5, atol=1e-5, err_msg="d samples / d knots")


@jax.jit
def values_at(spline: bspline.BSpline, ts: jax.Array) -> jax.Array:
    return jax.vmap(spline.value)(ts)


@jax.jit
def central_difference(spline: bspline.BSpline, ts: jax.Array) -> jax.Array:
    return (values_at(spline, ts + FD_STEP) - values_at(spline, ts - FD_STEP)) / (2 * FD_STEP)


@pytest.mark.parametrize("degree", [3, 4, 5])
def test_derivative_matches_finite_differences(degree):
    spline = random_spline(10 + degree, degree)
    ts = sample_times(spline)[1:-1]  # central differences need room on both sides
    velocity = spline.derivative()
    for name, curve, rate in (
        ("velocity", spline, velocity),
        ("acceleration", velocity, velocity.derivative()),
    ):
        assert_allclose(
            values_at(rate, ts),
            central_difference(curve, ts),
            rtol=FD_RTOL,
            atol=FD_RTOL,
            err_msg=name,
        )


def test_clamped_ends_are_end_control_points():
    spline = random_spline(0, 5)
    t_end = spline.knots[-1]
    ends = values_at(spline, jnp.stack([spline.knots[0], t_end, t_end + 1.0]))
    expected = jnp.stack([spline.ctrl[0], spline.ctrl[-1], spline.ctrl[-1]])
    assert_allclose(ends, expected, rtol=0, atol=1e-15, err_msg="start, end, held past the end")


def test_gradient_with_respect_to_knots_matches_finite_differences():
    spline = random_spline(1, 5)
    t = jnp.asarray(1.234)  # not a knot: the span does not change under the perturbation
    weights = jnp.asarray([1.0, -2.0, 0.5])

    def loss(knots):
        velocity = bspline.BSpline(knots, spline.ctrl, spline.degree).derivative()
        return jnp.dot(weights, velocity.value(t))

    grad = jax.jit(jax.grad(loss))(spline.knots)
    step = 1e-6
    basis = jnp.eye(spline.knots.shape[0])
    difference = jax.jit(
        jax.vmap(lambda e: loss(spline.knots + step * e) - loss(spline.knots - step * e))
    )
    central = difference(basis) / (2 * step)
    assert bool(jnp.all(jnp.isfinite(grad))), "finite gradient despite repeated knots"
    assert_allclose(grad, central, rtol=1e-6, atol=1e-7, err_msg="d velocity / d knots")


def test_gradient_with_respect_to_ctrl_is_the_basis():
    spline = random_spline(2, 4)
    t = jnp.asarray(0.77)
    jacobian = jax.jacobian(lambda c: bspline.evaluate(spline.knots, c, 4, t)[0])(spline.ctrl)
    basis = ScipyBSpline(np.asarray(spline.knots), np.eye(N_CTRL), 4)(0.77)
    assert_allclose(jacobian[:, 0], basis, rtol=0, atol=1e-12, err_msg="B_i(t)")


def test_quintic_trajectory_starts_and_ends_at_rest():
    """SPEC §4 knot layout: {0×6, t1..t5, t6×6}, 11 points, 3 equal at each end."""
    interior = jnp.cumsum(jnp.asarray([0.3, 0.2, 0.4, 0.25, 0.35]))
    t_end = interior[-1] + 0.5
    knots = jnp.concatenate([jnp.zeros(6), interior, jnp.full(6, t_end)])
    start, end = jnp.asarray([0.0, 1.0]), jnp.asarray([-50.0, 20.0])
    inner = jnp.asarray([[-5.0, 3.0], [-20.0, 8.0], [-30.0, 12.0], [-40.0, 15.0], [-45.0, 18.0]])
    ctrl = jnp.concatenate([jnp.tile(start[None], (3, 1)), inner, jnp.tile(end[None], (3, 1))])
    spline = bspline.BSpline(knots, ctrl, 5)
    values, velocity, acceleration = jax.jit(bspline.sample)(spline, jnp.stack([0.0, t_end]))
    assert_allclose(values, jnp.stack([start, end]), rtol=0, atol=1e-12, err_msg="position")
    assert_allclose(velocity, 0.0, rtol=0, atol=1e-12, err_msg="velocity at the ends")
    assert_allclose(acceleration, 0.0, rtol=0, atol=1e-12, err_msg="acceleration at the ends")


def test_vmaps_over_batches_of_splines():
    splines = [random_spline(s, 3) for s in range(4)]
    knots = jnp.stack([s.knots for s in splines])
    ctrl = jnp.stack([s.ctrl for s in splines])
    batched = jax.vmap(bspline.evaluate, in_axes=(0, 0, None, None))(knots, ctrl, 3, 1.5)
    single = jnp.concatenate([values_at(s, jnp.asarray([1.5])) for s in splines])
    assert_allclose(batched, single, rtol=0, atol=1e-15, err_msg="vmap over splines")
