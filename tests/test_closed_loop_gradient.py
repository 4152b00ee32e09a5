"""The closed loop is differentiable in the controller's gains (forward mode)."""

import jax
import jax.numpy as jnp
import pytest

from hexjax.config import convert
from hexjax.control import closed_loop as CL
from hexjax.control import controllers as C

from .helpers import thesis_path

DT = 1e-3  # s
GRADIENT_TOL = 1e-5  # forward-mode derivative against central differences, relative


# The default run checks the closed loop's gradient in all seven ASMC parameters against
# central differences (tests/test_tune.py); this one adds the sign of ∂error/∂K.
@pytest.mark.expensive
@pytest.mark.timeout(240)
def test_closed_loop_is_differentiable_in_the_gains(config, model):
    """d(mean squared position error)/d(switching gain) by forward mode, against differences."""
    desired = thesis_path(config, 1.0, duration=0.2)
    params = convert.controller_params(config.control)
    scenario = convert.scenario(config)._replace(disturbance_amplitude=jnp.asarray(0.5))
    controller = C.make_controller(model, "asmc", config.control.switching)
    plant = CL.analytic_plant(model, unroll_stages=False)  # its gradient compiles 3x faster

    def loss(gain):
        p = params._replace(sliding=params.sliding._replace(switching_gain=jnp.full(6, gain)))
        rollout = CL.closed_loop(plant, controller, p, desired, scenario, jax.random.key(0), DT)
        return jnp.mean((rollout.trace.pose[:, :3] - desired.pose[:, :3]) ** 2)

    # One compile: the forward-mode pass gives the loss too, for the differences.
    loss_and_slope = jax.jit(lambda g: jax.jvp(loss, (g,), (jnp.ones_like(g),)))
    gain, step = jnp.asarray(1.0), 1e-4
    _, slope = loss_and_slope(gain)
    numeric = (loss_and_slope(gain + step)[0] - loss_and_slope(gain - step)[0]) / (2 * step)
    assert slope < 0, "a larger switching gain lowers the error under disturbance"
    assert float(slope) == pytest.approx(float(numeric), rel=GRADIENT_TOL), "∂loss/∂K"
