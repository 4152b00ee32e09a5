"""A batch of closed loops as one scan whose every array has the batch as its last axis.

`jax.vmap(closed_loop.closed_loop)` batches a run by putting the batch first: each 6×6
product of the controller becomes a batched matrix product, each state a (B, 6) array whose
components sit across the fast axis, and XLA cuts a step into ~100 kernels that hand their
intermediates to each other through memory. `closed_loops` runs the same batch with the
batch as the **trailing (lane) axis** of every array — a pose (6, B), a gain matrix
(6, 6, B), a scenario's field (B,) — through the same scan (`closed_loop.run`, written
component-first) on the closed-form plant (`state_dynamics.pose_acceleration`), so that every
operation of a step is elementwise over the lanes and XLA can fuse a step into a few loops
over them. The vmapped per-run loop on the autodiff plant is its reference
(`tests/test_batched_loop.py`).

The arguments are those of a `jax.vmap` of `closed_loop.closed_loop`: each either batched
(a leading axis of B) or shared, as ``in_axes`` says; the `Rollout` comes back batch-first,
as vmap's would.
"""

import dataclasses
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
from jaxtyping import ArrayLike

from hexjax.control import controllers
from hexjax.control.closed_loop import (
    Rollout,
    Scenario,
    analytic_plant,
    initial_carry,
    loop_step,
    run,
)
from hexjax.mechanism import integrate
from hexjax.mechanism.dynamics import Model
from hexjax.mechanism.motion import Motion
from hexjax.runtime import lane_scan

__all__ = ["PARAMS_BATCHED", "InAxes", "closed_loops", "inertial"]


class InAxes(NamedTuple):
    """Which arguments of `closed_loops` carry the batch as their leading axis (0) and which
    are shared by every run (None), as `jax.vmap`'s ``in_axes``."""

    plant: int | None = None
    params: int | None = 0
    desired: int | None = None
    scenario: int | None = None
    key: int | None = None


PARAMS_BATCHED = InAxes()  # a batch of controller params, the rest shared


def _to_lanes(tree: Any, axis: int | None) -> Any:
    """A tree of runs (leading axis B if ``axis`` is 0, one run shared if None) with the
    batch as every leaf's last axis: B lanes, or 1 to broadcast."""
    if axis is None:
        return jax.tree.map(lambda x: jnp.asarray(x)[..., None], tree)
    if axis != 0:
        raise ValueError(f"in_axes: 0 or None, not {axis}")
    return jax.tree.map(lambda x: jnp.moveaxis(jnp.asarray(x), 0, -1), tree)


def _filled(tree: Any, lanes: int) -> Any:
    """A lanes-last tree with every leaf broadcast to all ``lanes``."""
    return jax.tree.map(lambda x: jnp.broadcast_to(x, (*x.shape[:-1], lanes)), tree)


def _of_runs(axis: int | None, fn, *args) -> Any:
    """``fn(*args)`` of every run: vmapped over the batch if ``axis`` is 0."""
    return jax.vmap(fn)(*args) if axis == 0 else fn(*args)


def inertial(model: Model) -> dict[str, Any]:
    """A `Model`'s fields but its geometry, by name: what a batch of plants may vary."""
    return {
        field.name: getattr(model, field.name)
        for field in dataclasses.fields(model)
        if field.name != "geometry"
    }


def _per_servo(value: ArrayLike, batched: bool) -> jax.Array:
    """A servo parameter of one value for all six or one a servo as one a servo, (6,) or
    (B, 6): as lanes, a batch's own value is then never read as a servo's."""
    value = jnp.asarray(value)
    if value.ndim == int(batched):
        value = jnp.broadcast_to(value[..., None], (*value.shape, controllers.N_JOINTS))
    return value


def _batch_size(trees, in_axes: InAxes) -> int:
    sizes = {
        jax.tree.leaves(tree)[0].shape[0]
        for tree, axis in zip(trees, in_axes, strict=True)
        if axis == 0 and jax.tree.leaves(tree)
    }
    if len(sizes) != 1:
        raise ValueError(f"closed_loops: the batched arguments' leading sizes {sorted(sizes)}")
    return sizes.pop()


def closed_loops(
    plant: Model,
    controller: controllers.Controller,
    params: Any,
    desired: Motion,
    scenario: Scenario,
    key: ArrayLike,
    dt: float,
    in_axes: InAxes = PARAMS_BATCHED,
    *,
    unroll_stages: bool = True,
    checkpoint_chunk: int | None = None,
    kernel: bool = False,
) -> Rollout:
    """The `closed_loop.closed_loop`s of a batch on the analytic plant, the batch as lanes.

    Args:
      plant: the plant's `Model`; batched, its geometry stays shared (one mechanism).
      controller: the controller (its functions are component-first).
      params, desired, scenario, key: as `closed_loop.closed_loop`'s, each batched or shared
        as ``in_axes`` says.
      dt: control step, s.
      in_axes: the `InAxes`; at least one argument batched.
      unroll_stages, checkpoint_chunk: as `closed_loop.analytic_plant`'s and `closed_loop`'s.
      kernel: the whole scan as one Pallas kernel (`hexjax.runtime.lane_scan`: on a GPU, each
        block of lanes keeps its state in registers for every step; in Pallas's interpreter
        on a CPU); not differentiable.

    Returns:
      The `Rollout` of every run, batch-first: the trace (B, N, 6) a field.
    """
    if any(jnp.ndim(x) for x in jax.tree.leaves(plant.geometry)):
        raise ValueError("closed_loops: a batch of plants shares one geometry")
    # A run's () and (6,) fields meet (B,) and (6, B) ones: NumPy's trailing alignment.
    with jax.numpy_rank_promotion("allow"):
        lanes = _batch_size((inertial(plant), params, desired, scenario, key), in_axes)
        args = _lane_arguments(plant, controller, params, desired, scenario, key, in_axes, lanes)
        if kernel:
            rollout = _kernel_loop(controller, args, dt, lanes)
        else:
            plant = analytic_plant(args.plant, unroll_stages, closed_form=True)
            rollout = run(
                plant,
                controller,
                args.params,
                args.controller_state,
                args.targets,
                args.start,
                args.scenario,
                args.noise,
                dt,
                checkpoint_chunk,
            )
    return jax.tree.map(lambda x: jnp.moveaxis(x, -1, 0), rollout)


class _LaneArguments(NamedTuple):
    """`closed_loop.run`'s arguments for a batch, every leaf's last axis the lanes (B, or 1 to
    broadcast); the plant as a `Model`."""

    plant: Model
    params: Any
    controller_state: Any
    targets: controllers.Target
    start: integrate.State
    scenario: Scenario
    noise: jax.Array


def _lane_arguments(plant, controller, params, desired, scenario, key, in_axes, lanes):
    """The `_LaneArguments` of `closed_loops`' (per-run arguments batched by ``in_axes``)."""
    num_steps = desired.t.shape[-1]
    draw = lambda k: jax.random.normal(k, (num_steps, 2, controllers.N_JOINTS), desired.q.dtype)
    starting = lambda d: integrate.State(d.pose[0], d.pose_dot[0])
    batched = in_axes.plant == 0
    plant = plant.replace(
        viscous_friction=_per_servo(plant.viscous_friction, batched),
        coulomb_friction=_per_servo(plant.coulomb_friction, batched),
    )
    state = _of_runs(in_axes.params, controller.init, params)
    return _LaneArguments(
        plant=plant.replace(**_to_lanes(inertial(plant), in_axes.plant)),
        params=_to_lanes(params, in_axes.params),
        controller_state=_filled(_to_lanes(state, in_axes.params), lanes),
        targets=_to_lanes(_of_runs(in_axes.desired, controller.targets, desired), in_axes.desired),
        start=_filled(
            _to_lanes(_of_runs(in_axes.desired, starting, desired), in_axes.desired), lanes
        ),
        scenario=_to_lanes(scenario, in_axes.scenario),
        noise=_to_lanes(_of_runs(in_axes.key, draw, key), in_axes.key),
    )


def _kernel_loop(controller, args: _LaneArguments, dt: float, lanes: int) -> Rollout:
    """`closed_loop.run` of the lanes as one Pallas kernel (`lane_scan.scan`)."""

    def step(consts, carry, inputs):
        model, params, scenario = consts
        target, k, noise = inputs
        inputs = (target, k[0], noise)
        # RK4's stages rolled: one stage's code in the kernel, a loop of four.
        plant = analytic_plant(model, unroll_stages=False, closed_form=True)
        return loop_step(plant, controller, params, scenario, dt)(carry, inputs)

    num_steps = args.noise.shape[0]
    plant = analytic_plant(args.plant, closed_form=True)
    carry = _filled(initial_carry(plant, args.controller_state, args.start, num_steps), lanes)
    steps = jnp.arange(num_steps)[:, None]  # shared, a trailing 1 as every shared leaf's
    inputs = (args.targets, steps, args.noise)
    consts = (args.plant, args.params, args.scenario)
    carry, trace = lane_scan.scan(step, consts, carry, inputs, lanes=lanes)
    return Rollout(trace, carry.diverged, carry.diverged_step)
