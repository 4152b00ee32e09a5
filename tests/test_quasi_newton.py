"""BFGS with a backtracking line search, one evaluation a step (`hexjax.control.quasi_newton`):
a quadratic solved in a dozen evaluations, H near its inverse Hessian, the Rosenbrock valley
descended far faster than adam at the same evaluations, a rejected trial backtracked from the
accepted point, a non-finite one treated as rejected, and the tuner's held rows never moving."""

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest

from hexjax.control import quasi_newton
from hexjax.control import tuning as tune

TOL = 1e-8  # on a quadratic's minimiser after a dozen evaluations
H_TOL = 0.05  # of A⁻¹'s largest entry, H against the inverse Hessian (unit steps, not exact line searches)


def _descend(opt, loss, x, evaluations):
    """The losses at each evaluated point and the optimiser's final state."""
    state, values = opt.init(x), []
    value_and_grad = jax.jit(jax.value_and_grad(loss))
    for _ in range(evaluations):
        value, grad = value_and_grad(x)
        values.append(float(value))
        updates, state = opt.update(grad, state, x, value=value)
        x = optax.apply_updates(x, updates)
    return np.asarray(values), state


def _quadratic():
    a = jnp.asarray([[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]])
    b = jnp.asarray([1.0, -2.0, 0.5])
    return a, b, lambda x: 0.5 * x @ a @ x - b @ x


def test_a_quadratic_is_solved_and_h_nears_its_inverse_hessian():
    a, b, loss = _quadratic()
    values, state = _descend(quasi_newton.bfgs(1.0, 10.0), loss, jnp.zeros(3), 12)
    np.testing.assert_allclose(state.point, jnp.linalg.solve(a, b), atol=TOL, err_msg="x*")
    inverse = jnp.linalg.inv(a)
    atol = H_TOL * float(jnp.max(jnp.abs(inverse)))
    np.testing.assert_allclose(state.inverse_hessian, inverse, atol=atol, err_msg="H against A⁻¹")
    accepted = np.minimum.accumulate(values)
    assert np.all(np.diff(accepted) <= 0), "the accepted losses never rise"


def test_the_rosenbrock_valley_is_descended_far_below_adams_loss():
    def rosenbrock(x):
        return jnp.sum(100.0 * (x[1:] - x[:-1] ** 2) ** 2 + (1.0 - x[:-1]) ** 2)

    start = jnp.asarray([-1.2, 1.0, -0.5, 0.8])
    bfgs, _ = _descend(quasi_newton.bfgs(0.5, 1.0), rosenbrock, start, 60)
    adam, _ = _descend(optax.adam(0.05), rosenbrock, start, 60)
    assert bfgs.min() < 1e-6, f"BFGS reached {bfgs.min():.3g} in 60 evaluations"
    assert bfgs.min() < 1e-3 * adam.min(), f"adam {adam.min():.3g}, BFGS {bfgs.min():.3g}"


def test_a_rejected_trial_backtracks_from_the_accepted_point():
    opt = quasi_newton.bfgs(1.0, 1.0)
    x = jnp.asarray([2.0])
    state = opt.init(x)
    # The first evaluation is accepted: the trial is a step of 1 down the gradient.
    updates, state = opt.update(jnp.asarray([4.0]), state, x, value=jnp.asarray(4.0))
    trial = x + updates
    np.testing.assert_allclose(trial, [1.0], err_msg="first_step along −g")
    # A trial whose loss rose is rejected: the next trial lies between x and it, in
    # [0.1, 0.5] of the step; the quadratic through f = 4, f' = −4 and f(1) = 9 has its
    # minimiser at α = 4 / (2 (9 − 4 + 4)) = 2/9.
    updates, state = opt.update(jnp.asarray([-3.0]), state, trial, value=jnp.asarray(9.0))
    np.testing.assert_allclose(trial + updates, [2.0 - 2.0 / 9.0], rtol=1e-12)
    np.testing.assert_allclose(state.point, x, err_msg="still the accepted point")
    # A non-finite trial is rejected too, the step cut to a tenth.
    updates, state = opt.update(jnp.asarray([jnp.nan]), state, trial + updates, value=jnp.nan)
    np.testing.assert_allclose(float(state.step), 0.1 * 2.0 / 9.0, rtol=1e-12)


def test_the_tuners_bfgs_never_moves_a_held_parameter():
    fixed = ("switching_gain", "boundary_layer")
    rows = jnp.asarray([i for i, (_, name) in enumerate(tune.TUNED) if name in fixed])
    target = jnp.linspace(-1.0, 1.0, len(tune.TUNED))
    opt = tune.optimizer(0.1, 8, 1.0, fixed, "bfgs", 0.5)
    values, state = _descend(opt, lambda th: jnp.sum((th - target) ** 2), jnp.zeros(7), 8)
    point = optax.tree_utils.tree_get(state, "point")
    np.testing.assert_array_equal(point[rows], 0.0, err_msg="held at the start")
    free = np.delete(np.arange(7), rows)
    np.testing.assert_allclose(point[free], target[free], atol=1e-6, err_msg="the others solved")
    with pytest.raises(ValueError, match="adam or bfgs"):
        tune.optimizer(0.1, 8, 1.0, (), "lbfgs")
