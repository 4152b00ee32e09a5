"""Gradient polish (`hexjax.moo.polish`): a member descends its Chebyshev scalarisation and stays
feasible, one aimed along a gap's ray lands where the ray meets the front, and members
climbing their hypervolume together spread along the front, on a problem whose front is
known."""

import functools
import itertools

import jax
import jax.numpy as jnp
import numpy as np
from numpy.testing import assert_allclose, assert_array_equal

from hexjax.moo import polish
from hexjax.moo.indicators import hypervolume

SETTINGS = polish.Settings(learning_rate=0.02, penalty=100.0, temperature=0.01)
LOWER, UPPER = jnp.zeros(2), jnp.ones(2)
LOWEST, SPREAD = jnp.zeros(2), jnp.ones(2)


def two_discs(x):
    """f = squared distances to (0, 0) and (1, 0), whose front is the segment between them;
    the constraint x0 <= 0.8 cuts it."""
    f = jnp.stack([jnp.sum(x**2), (x[0] - 1.0) ** 2 + x[1] ** 2])
    return f, jnp.maximum(x[0] - 0.8, 0.0)


@jax.jit
def polish_all(x):
    f = jax.vmap(two_discs)(x)[0]
    weights = jax.vmap(polish.chebyshev_weights, (0, None, None))(f, LOWEST, SPREAD)
    y, g = polish.polish(two_discs, x, weights, LOWER, UPPER, LOWEST, SPREAD, SETTINGS, 60)
    return f, y, g


def test_each_member_lowers_its_scalarisation_and_stays_feasible():
    x = jnp.asarray(np.random.default_rng(0).uniform([0.1, 0.2], [0.7, 0.9], (16, 2)))
    f, y, g = (np.asarray(a) for a in polish_all(x))
    f_y, cv_y = (np.asarray(a) for a in jax.vmap(two_discs)(jnp.asarray(y)))
    for i in range(len(x)):
        weights = polish.chebyshev_weights(f[i], LOWEST, SPREAD)
        start = polish.scalarisation(f[i], weights, LOWEST, SPREAD, SETTINGS.temperature)
        assert g[i] < start, f"member {i}: scalarisation {g[i]} not below {start}"
        assert_allclose(
            g[i], polish.scalarisation(f_y[i], weights, LOWEST, SPREAD, SETTINGS.temperature)
        )
    assert np.all(cv_y <= 0), "polished members stay feasible"
    assert np.all(f_y <= f + 1e-12), "along its own ray every objective improves or holds"
    assert np.max(np.abs(y[:, 1])) < 0.1 * np.max(np.abs(np.asarray(x)[:, 1])), "towards the front"


def test_weights_point_at_the_member():
    f = jnp.array([0.2, 0.6])
    weights = np.asarray(polish.chebyshev_weights(f, LOWEST, SPREAD))
    shifted = np.asarray(f) + polish.UTOPIA
    assert_allclose(weights * shifted, np.full(2, np.mean(weights * shifted)), rtol=1e-12)
    assert_allclose(weights.sum(), 1.0, rtol=1e-15)


def test_gap_rays_aim_into_the_widest_gap_first():
    # Members crowd both ends of a two-objective front; the gap between them is at 1:1.
    f_hat = np.array([[0.0, 1.0], [0.05, 0.9], [0.1, 0.8], [0.8, 0.1], [0.9, 0.05], [1.0, 0.0]])
    nearest, directions = polish.gap_rays(f_hat, 3)
    assert_allclose(directions.sum(axis=1), 1.0, rtol=1e-12)
    assert abs(directions[0, 0] - 0.5) <= 0.05, f"first ray {directions[0]}, not into the gap"
    shifted = f_hat + polish.UTOPIA
    members = shifted / shifted.sum(axis=1, keepdims=True)
    assert np.all(directions >= members.min(axis=0)) and np.all(directions <= members.max(axis=0))
    distance = np.linalg.norm(directions[:, None] - members[None], axis=-1)
    assert_array_equal(nearest, distance.argmin(axis=1))
    assert len({tuple(d) for d in directions}) == 3, "distinct rays"
    assert polish.gap_rays(f_hat, 10**4)[0].size <= 21, "no more rays than the lattice holds"


def test_a_member_polished_along_a_ray_lands_where_the_ray_meets_the_front():
    direction = jnp.array([[0.3, 0.7]])
    # On the front x = (s, 0), f = (s², (1 − s)²); the ray holds f + z*'s ratio 3 : 7.
    s = np.linspace(0.0, 1.0, 100_001)
    s = s[np.argmin(np.abs(7 * (s**2 + polish.UTOPIA) - 3 * ((1 - s) ** 2 + polish.UTOPIA)))]
    x = jnp.array([[0.6, 0.3]])
    weights = polish.ray_weights(direction)
    y, g = polish.polish(two_discs, x, weights, LOWER, UPPER, LOWEST, SPREAD, SETTINGS, 200)
    assert_allclose(np.asarray(y)[0], [s, 0.0], atol=0.02)
    f = two_discs(x[0])[0]
    start = polish.scalarisation(f, weights[0], LOWEST, SPREAD, SETTINGS.temperature)
    assert g[0] < start


def test_members_polished_in_batches_over_devices_equal_one_batch_and_the_rest_stay():
    x = jnp.asarray(np.random.default_rng(1).uniform([0.1, 0.2], [0.7, 0.9], (16, 2)))
    f, whole, whole_g = polish_all(x)
    weights = jax.vmap(polish.chebyshev_weights, (0, None, None))(f, LOWEST, SPREAD)

    @functools.partial(jax.jit, static_argnames="n_devices")
    def in_batches(count, n_devices):
        args = (x, weights, LOWER, UPPER, LOWEST, SPREAD, SETTINGS, 60)
        return polish.polish(two_discs, *args, count=count, batch_size=3, n_devices=n_devices)

    for count, n_devices in itertools.product((16, 7, 1), (1, 2)):
        y, g = (np.asarray(a) for a in in_batches(count, n_devices))
        # the same descent; a batch of 3 may round otherwise than one of 16 (vector widths)
        assert_allclose(y[:count], np.asarray(whole)[:count], rtol=1e-13, atol=1e-15)
        assert_allclose(g[:count], np.asarray(whole_g)[:count], rtol=1e-13)
        assert_array_equal(y[count:], np.asarray(x)[count:]), "rows past count not descended"
        assert np.all(np.isinf(g[count:]))


def _volume(x):
    f, cv = jax.vmap(two_discs)(jnp.asarray(x))
    reference = np.full(2, polish.REFERENCE)
    return hypervolume(np.asarray(f)[np.asarray(cv) <= 0], reference)


@functools.partial(jax.jit, static_argnames=("steps", "n_devices"))
def climb(x, count, steps=60, n_devices=1):
    return polish.ascend_hypervolume(
        two_discs,
        x,
        LOWER,
        UPPER,
        LOWEST,
        SPREAD,
        0.01,
        100.0,
        steps,
        count=count,
        n_devices=n_devices,
    )


def test_members_climbing_the_hypervolume_spread_along_the_front_and_stay_feasible():
    # Crowded near one end of the front x = (s, 0), s in [0, 0.8], and a little off it.
    s = np.linspace(0.05, 0.25, 8)
    x = jnp.asarray(np.column_stack([s, np.full(8, 0.05)]))
    y = np.asarray(climb(x, 8))
    _, cv = jax.vmap(two_discs)(jnp.asarray(y))
    assert np.all(np.asarray(cv) <= 0), "every member ends feasible"
    assert _volume(y) > _volume(x) + 0.05, f"volume {_volume(y)} from {_volume(x)}"
    assert y[:, 0].max() > 0.4, "the members spread out along the front"
    assert np.max(np.abs(y[:, 1])) < 0.01, "onto the front"
    # its gradient steps alone: halving the steps climbs less far
    assert _volume(np.asarray(climb(x, 8, steps=20))) < _volume(y)


def test_the_climb_keeps_a_members_last_feasible_iterate_and_ignores_rows_past_count():
    x = jnp.asarray([[0.2, 0.1], [0.5, 0.1], [0.95, 0.3], [0.3, 0.0]])
    y = np.asarray(climb(x, 3))
    assert_array_equal(y[3], np.asarray(x)[3]), "a row past count does not move"
    alone = np.asarray(climb(x[:3], 3))
    assert_allclose(y[:3], alone, rtol=1e-13), "nor counts in the volume"
    assert np.all(np.asarray(jax.vmap(two_discs)(jnp.asarray(y[:3]))[1]) <= 0)
    assert y[2, 0] <= 0.8, "the infeasible member is brought back by the penalty"
    for n_devices in (1, 2):
        assert_allclose(np.asarray(climb(x, 3, n_devices=n_devices)), y, rtol=1e-13)
