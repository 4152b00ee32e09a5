"""`hexjax.control.batched_loop.closed_loops` (the batch as lanes, the closed-form plant)
against `jax.vmap` of `closed_loop.closed_loop` on the autodiff plant, its reference: a
batch of plants, controller params, scenarios (noise, servo lag, a payload picked up) and
keys, each batched or shared, for every controller."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hexjax.config import with_overlay
from hexjax.control import batched_loop, closed_loop, controllers
from hexjax.control.plant_change import PlantChange, PlantShift
from hexjax.jobs import simulate as simulate_job

BATCH, DURATION = 4, 0.3
RTOL = {"pose": 1e-12, "q": 1e-12, "q_measured": 1e-12, "q_dot": 1e-11}
TORQUE_RTOL = 1e-10  # the switching term amplifies the state's round-off


def _problem(config, kind):
    config = with_overlay(
        config, {"simulation": {"duration_s": DURATION}, "control": {"controller": kind}}
    )
    (plant, nominal, params, desired, scenario, key), static = simulate_job.rollout_inputs(config)
    controller = controllers.make_controller(nominal, kind, config.control.switching)
    return plant, controller, params, desired, scenario, key, config.simulation.time_step


def _batched(tree):
    return jax.tree.map(lambda x: jnp.stack([jnp.asarray(x)] * BATCH), tree)


def _spread(plant, params, scenario, key):
    """Every argument batched, each run of its own."""
    spread = jnp.linspace(0.0, 1.0, BATCH)
    plants = plant.replace(**_batched(batched_loop.inertial(plant)))
    plants = plants.replace(platform_mass=plant.platform_mass * (0.9 + 0.3 * spread))
    params = jax.tree.map(
        lambda x: x * (1 + 0.2 * spread.reshape(-1, *[1] * (x.ndim - 1))), _batched(params)
    )
    change = PlantChange(
        jnp.full(BATCH, DURATION / 2),
        jnp.zeros(BATCH),
        PlantShift(0.5 * spread, 0.02 * spread, jnp.zeros(BATCH)),
    )
    scenarios = _batched(scenario)._replace(
        encoder_noise=2e-4 * spread, torque_lag=0.01 * spread, plant_change=change
    )
    return plants, params, scenarios, jax.random.split(key, BATCH)


def _reference(plant, controller, params, desired, scenario, key, dt, in_axes):
    def one(fields, params, desired, scenario, key):
        model = plant.replace(**fields)
        return closed_loop.closed_loop(
            closed_loop.analytic_plant(model, closed_form=False),
            controller,
            params,
            desired,
            scenario,
            key,
            dt,
        )

    axes = (in_axes.plant, in_axes.params, in_axes.desired, in_axes.scenario, in_axes.key)
    fields = batched_loop.inertial(plant)
    return jax.jit(jax.vmap(one, axes))(fields, params, desired, scenario, key)


def _compare(want, got):
    for name in closed_loop.Trace._fields:
        expected, value = (
            np.asarray(getattr(want.trace, name)),
            np.asarray(getattr(got.trace, name)),
        )
        assert value.shape == expected.shape, name
        scale = max(np.max(np.abs(expected)), 1e-300)
        rtol = RTOL.get(name, TORQUE_RTOL)
        np.testing.assert_allclose(value, expected, rtol=0, atol=rtol * scale, err_msg=name)
    np.testing.assert_array_equal(got.diverged, want.diverged)
    np.testing.assert_array_equal(got.diverged_step, want.diverged_step)


@pytest.mark.parametrize("kind", ["asmc", "smc", "adaptive_pd"])
def test_every_argument_batched(config, kind):
    plant, controller, params, desired, scenario, key, dt = _problem(config, kind)
    plants, params, scenarios, keys = _spread(plant, params, scenario, key)
    in_axes = batched_loop.InAxes(plant=0, params=0, desired=None, scenario=0, key=0)
    want = _reference(plants, controller, params, desired, scenarios, keys, dt, in_axes)
    run = jax.jit(
        lambda *a: batched_loop.closed_loops(*a[:1], controller, *a[1:], dt=dt, in_axes=in_axes)
    )
    got = run(plants, params, desired, scenarios, keys)
    _compare(want, got)
    assert np.ptp(np.asarray(got.trace.pose)[:, -1, 2]) > 0, "the runs differ"


def test_params_batched_the_rest_shared(config):
    plant, controller, params, desired, scenario, key, dt = _problem(config, "asmc")
    gains = jnp.geomspace(0.03, 3.0, BATCH)
    params = _batched(params)
    params = params._replace(
        sliding=params.sliding._replace(switching_gain=jnp.broadcast_to(gains[:, None], (BATCH, 6)))
    )
    in_axes = batched_loop.InAxes()
    want = _reference(plant, controller, params, desired, scenario, key, dt, in_axes)
    got = jax.jit(
        lambda p: batched_loop.closed_loops(plant, controller, p, desired, scenario, key, dt)
    )(params)
    _compare(want, got)


def test_a_batch_of_geometries_is_refused(config):
    plant, controller, params, desired, scenario, key, dt = _problem(config, "asmc")
    plants = plant.replace(geometry=_batched(plant.geometry))
    with pytest.raises(ValueError, match="geometry"):
        batched_loop.closed_loops(plants, controller, _batched(params), desired, scenario, key, dt)


@pytest.mark.expensive
def test_the_kernel_equals_the_lanes_program(config):
    """The whole scan as one Pallas kernel (in the interpreter on a CPU)."""
    plant, controller, params, desired, scenario, key, dt = _problem(config, "asmc")
    desired = jax.tree.map(lambda x: x[:5], desired)
    plants, params, scenarios, keys = _spread(plant, params, scenario, key)
    in_axes = batched_loop.InAxes(plant=0, params=0, scenario=0, key=0)
    run = lambda kernel: jax.jit(
        lambda *a: batched_loop.closed_loops(
            *a[:1], controller, *a[1:], dt=dt, in_axes=in_axes, kernel=kernel
        )
    )(plants, params, desired, scenarios, keys)
    _compare(run(False), run(True))
