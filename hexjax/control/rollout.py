"""One closed-loop run as a jitted program over its data (SPEC §7): `rollout`.

`hexjax.control.closed_loop.closed_loop` takes a `Plant` and a `Controller`, functions that
close over their models; `rollout` takes the models as arguments instead and builds the two
inside, so that every run of the same shapes, whatever its plant's masses or its nominal
model, shares one compilation. The plant is chosen by a static ``plant_of``, a function from
the plant's data to its `Plant`: `AnalyticPlant` (RK4 on a `Model`) or
`hexjax.mjx.plant.closed_loop_plant` (MuJoCo on an `MjxHexapod`).
"""

import functools
from collections.abc import Callable
from typing import Any, NamedTuple

import jax
from jaxtyping import ArrayLike

from hexjax.control import closed_loop, controllers
from hexjax.control.closed_loop import Plant, Rollout, Scenario
from hexjax.mechanism.dynamics import Model
from hexjax.mechanism.motion import Motion

__all__ = ["ANALYTIC", "AnalyticPlant", "PlantOf", "rollout"]

PlantOf = Callable[[Any], Plant]  # the plant's data (a `Model`, an `MjxHexapod`) -> its `Plant`


class AnalyticPlant(NamedTuple):
    """``plant_of`` for the analytic plant: a `Model` -> `closed_loop.analytic_plant`.

    A tuple, so that equal choices hash equal and share a compilation.
    """

    unroll_stages: bool = True  # unroll RK4's stages: faster to run, slower to compile

    def __call__(self, model: Model) -> Plant:
        return closed_loop.analytic_plant(model, self.unroll_stages)


ANALYTIC = AnalyticPlant()  # the analytic plant, its RK4 stages unrolled


@functools.partial(jax.jit, static_argnames=("plant_of", "controller_kind", "switching", "dt"))
def rollout(
    plant_data: Any,
    nominal: Model,
    params: Any,
    desired: Motion,
    scenario: Scenario,
    key: ArrayLike,
    *,
    plant_of: PlantOf = ANALYTIC,
    controller_kind: str = "asmc",
    switching: str = "sign",
    dt: float,
) -> Rollout:
    """The controller ``controller_kind`` on the plant ``plant_of(plant_data)`` along
    ``desired``: `closed_loop.closed_loop` with the models as arguments.

    Args:
      plant_data: what ``plant_of`` builds the plant from (the plant's `Model` for
        `AnalyticPlant`).
      nominal: the controller's model (`controllers.make_controller`).
      params: the controller's params pytree.
      desired: the desired `Motion` at the N control steps.
      scenario: disturbance, sensors, saturation, divergence bound.
      key: PRNG key of the sensor noise.
      plant_of: static, the plant's constructor (`PlantOf`).
      controller_kind, switching: static, as `controllers.make_controller`'s.
      dt: static, the control step, s.

    Returns:
      The `Rollout` of the N steps.
    """
    controller = controllers.make_controller(nominal, controller_kind, switching)
    plant = plant_of(plant_data)
    return closed_loop.closed_loop(plant, controller, params, desired, scenario, key, dt)
