"""`hexjax.runtime.lane_scan` (its step unrolled by `hexjax.runtime.component_unroll`) against
`lax.scan` of the same step: on a CPU in Pallas's interpreter, on a GPU as the Triton kernel."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hexjax.runtime import lane_scan

LANES, STEPS = 40, 7  # 40 lanes: two blocks of 32, the second padded


def _step(consts, carry, x):
    """A step with what the closed loop's has: products over component axes, a shared input
    with a trailing 1, slices and a concatenation, rounding, selects, reductions over
    components, inner scans (unrolled, and rolled as a loop), boolean and integer carries."""
    matrix, offset, threshold = consts
    v, flag, step = carry
    noise, shared, k = x
    w = jnp.sum(matrix * v[None], axis=1) + offset + 0.1 * noise * shared
    w = w * (1 + 0.01 * k)
    w = jnp.concatenate([jnp.sin(w[:2]), jnp.round(w[2:] * 3) / 3])
    w = jnp.where(jnp.abs(w) > 2, w / 2, w)

    def inner(c, a):
        return c * a + jnp.tanh(c), c

    w, _ = jax.lax.scan(inner, w, jnp.array([0.5, 0.25, 1.0]), unroll=True)
    w, _ = jax.lax.scan(lambda c, a: (inner(c, a)[0], None), w, jnp.array([0.3, -0.2]))
    failed = flag | (jnp.max(jnp.abs(w), axis=0) > threshold)
    step = jnp.where(failed & ~flag, k, step)
    return (jnp.arctan2(w, 1 + v**2), failed, step), (w, jnp.swapaxes(matrix, 0, 1)[0] * w[:1])


def _inputs(seed):
    rng = np.random.default_rng(seed)
    consts = (
        jnp.asarray(rng.normal(size=(3, 3, LANES))),
        jnp.asarray(rng.normal(size=(3, 1))),
        jnp.linspace(0.3, 1.0, LANES),
    )
    init = (
        jnp.asarray(rng.normal(size=(3, LANES))),
        jnp.zeros(LANES, bool),
        jnp.full(LANES, STEPS),
    )
    xs = (
        jnp.asarray(rng.normal(size=(STEPS, 3, LANES))),
        jnp.asarray(rng.normal(size=(STEPS, 3, 1))),
        jnp.arange(STEPS),
    )
    return consts, init, xs


@pytest.mark.parametrize("seed", [0, 1])
def test_scan_equals_lax_scan(seed):
    consts, init, xs = _inputs(seed)
    want = jax.lax.scan(lambda c, x: _step(consts, c, x), init, xs)
    run = jax.jit(lambda c, i, x: lane_scan.scan(_step, c, i, x, lanes=LANES, block=32))
    got = run(consts, init, xs)
    assert jax.tree.structure(got) == jax.tree.structure(want)
    for expected, value in zip(jax.tree.leaves(want), jax.tree.leaves(got), strict=True):
        assert value.shape == expected.shape and value.dtype == expected.dtype
        np.testing.assert_allclose(np.asarray(value), np.asarray(expected), rtol=1e-13, atol=1e-13)
    failed = np.asarray(got[0][1])
    assert np.any(failed) and not np.all(failed), "the flag and step paths run, not everywhere"


def test_a_lane_array_out_of_place_is_refused():
    consts, init, xs = _inputs(0)

    def transposed(consts, carry, x):
        v, flag, step = carry
        return (jnp.swapaxes(jnp.broadcast_to(v, (3, 3, LANES)), 0, 2)[:3, :3, 0].T, flag, step), v

    with pytest.raises(NotImplementedError, match="lanes"):
        lane_scan.scan(transposed, consts, init, xs, lanes=LANES, block=LANES)
