"""Gradient polish of a Pareto front (SPEC §8.2): each member descends its own scalarisation.

For a front member x with objectives normalised to the front's range, ``f̂(x)``, the weights
``w ∝ 1 / (f̂(x) − z*)`` (z* a point just below the front's ideal point) make x the minimiser
of the Chebyshev scalarisation ``g(y) = max_i w_i (f̂_i(y) − z*_i)`` along the ray from z*
through f̂(x): descending g moves x towards the true front without sliding along it. The max
is smoothed (log-sum-exp at a small temperature) and the constraint violation enters as a
penalty ``ρ · cv(y)``; the box bounds are kept by clipping after each step. Each member keeps
the iterate of least g among those without violation (the start itself, if none is better).

The members can also move together: `ascend_hypervolume` climbs the front's hypervolume (the
objectives normalised as above, reference 1.1 in each) by the gradient of its exact volume
(`hexjax.moo.indicators.dominated_volume`) through every member's evaluation, which spreads the
members along the front where the volume gains most and brings each nearer to it.

The same descent as the first fills the front's gaps: `gap_rays` picks the rays of a simplex
lattice of directions farthest from every member's, and the member nearest each; that member
descended along the ray's weights (`ray_weights`) lands on the front where the ray meets it,
a new member wherever no other dominates it.

Pure functions of arrays; `polish` deals a front's members out over devices, each descending
its share a batch at a time, one `lax.scan` a batch whose step evaluates its members
(vmapped) — traced once, not batched after the fact; `ascend_hypervolume` deals them out the
same way, in one batch a device. Written for `hexjax.jobs.plan`, independent of the hexapod:
``evaluate`` is any differentiable ``y (d,) -> (f (m,), cv ())``.
"""

import itertools
from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from hexjax.moo.indicators import dominated_volume
from hexjax.runtime import sharding

__all__ = [
    "Settings",
    "ascend_hypervolume",
    "chebyshev_weights",
    "gap_rays",
    "polish",
    "ray_weights",
    "scalarisation",
]

UTOPIA = 0.05  # z* below the ideal point, as a fraction of each objective's range on the front
REFERENCE = 1.1  # the hypervolume's reference point in each normalised objective


class Settings(NamedTuple):
    """Polish hyperparameters, a pytree of scalars."""

    learning_rate: float  # adam's, in decision units
    penalty: float  # ρ, on the constraint violation
    temperature: float  # of the smooth max, in normalised objective units


def chebyshev_weights(f: jax.Array, lowest: jax.Array, spread: jax.Array) -> jax.Array:
    """(..., m) weights that point the Chebyshev scalarisation at the objectives ``f (..., m)``.

    ``w ∝ 1 / (f̂ − z*)`` with ``f̂ = (f − lowest) / spread`` (``lowest``, ``spread`` (m,), or
    (..., m) broadcasting against ``f``) and ``z* = −UTOPIA``, normalised to sum 1 over the
    objectives.
    """
    inverse = 1.0 / ((f - lowest) / spread + UTOPIA)
    return inverse / jnp.sum(inverse, axis=-1, keepdims=True)


def ray_weights(directions: jax.Array) -> jax.Array:
    """(..., m) Chebyshev weights that aim at the rays ``directions (..., m)`` (positive, each
    summing to 1) from z*: ``w ∝ 1 / direction``, normalised to sum 1."""
    inverse = 1.0 / directions
    return inverse / jnp.sum(inverse, axis=-1, keepdims=True)


def _simplex_lattice(m: int, partitions: int) -> np.ndarray:
    """(r, m) every point of the unit simplex whose coordinates are multiples of
    1 / ``partitions`` (Das and Dennis's lattice)."""
    heads = [
        c for c in itertools.product(range(partitions + 1), repeat=m - 1) if sum(c) <= partitions
    ]
    grid = np.array(heads).reshape(-1, m - 1)
    return np.column_stack([grid, partitions - grid.sum(axis=1)]) / partitions


def gap_rays(f_hat: np.ndarray, count: int, partitions: int = 20) -> tuple[np.ndarray, np.ndarray]:
    """The ``count`` rays from z* that a front's members leave most uncovered.

    A member's ray is the direction of ``f̂ − z*`` (as a point of the unit simplex); the
    candidates are the points of a simplex lattice (``partitions`` parts an edge) within the
    members' range of directions and off its faces (a direction with a zero coordinate has an
    infinite Chebyshev weight), chosen greedily each farthest (Euclidean, on the simplex)
    from every member and every ray chosen before it.

    Args:
      f_hat: (k, m) the members' normalised objectives (as `chebyshev_weights` normalises).
      count: rays wanted (at most the lattice points in range).

    Returns:
      ``(nearest (count,), directions (count, m))``: each ray's nearest member (a row of
      ``f_hat``) and its direction, positive and summing to 1.
    """
    shifted = np.asarray(f_hat) + UTOPIA
    members = shifted / shifted.sum(axis=1, keepdims=True)
    lattice = _simplex_lattice(members.shape[1], partitions)
    in_range = (lattice >= members.min(axis=0)) & (lattice <= members.max(axis=0))
    inside = np.all(in_range & (lattice > 0), axis=1)
    lattice = lattice[inside]
    to_members = np.linalg.norm(lattice[:, None] - members[None], axis=-1)
    uncovered = to_members.min(axis=1)
    chosen = []
    for _ in range(min(count, len(lattice))):
        chosen.append(int(np.argmax(uncovered)))
        uncovered = np.minimum(uncovered, np.linalg.norm(lattice - lattice[chosen[-1]], axis=-1))
    return to_members[chosen].argmin(axis=1), lattice[chosen]


def scalarisation(
    f: jax.Array,
    weights: jax.Array,
    lowest: jax.Array,
    spread: jax.Array,
    temperature: jax.Array,
) -> jax.Array:
    """() smooth Chebyshev function ``T log Σ exp(w_i (f̂_i − z*_i) / T)`` of ``f (m,)``."""
    scaled = weights * ((f - lowest) / spread + UTOPIA)
    return temperature * jax.nn.logsumexp(scaled / temperature)


def polish(
    evaluate: Callable[[jax.Array], tuple[jax.Array, jax.Array]],
    x: jax.Array,
    weights: jax.Array,
    lower: jax.Array,
    upper: jax.Array,
    lowest: jax.Array,
    spread: jax.Array,
    settings: Settings,
    steps: int,
    *,
    count: jax.Array | None = None,
    batch_size: int | None = None,
    n_devices: int = 1,
) -> tuple[jax.Array, jax.Array]:
    """Each member descended along its own Chebyshev scalarisation by adam.

    A member's descent does not depend on the others' (adam is elementwise), so the first
    ``count`` rows are dealt out in turn over ``n_devices`` devices (`hexjax.runtime.sharding`), and
    each device descends its share ``batch_size`` rows at a time, one `jax.lax.scan` a batch,
    in a loop that stops after its last batch holding one of them: the cost follows
    ``count``, not ``k``.

    Args:
      evaluate: ``y (d,) -> (f (m,), cv ())``, differentiable (objectives minimised, cv >= 0).
      x: (k, d) the members.
      weights: (k, m) each member's scalarisation weights (`chebyshev_weights` of its own
        objectives descends towards the front along its ray).
      lower, upper: (d,) box bounds.
      lowest, spread: (m,) the front's least objectives and their range (> 0).
      settings: hyperparameters.
      steps: gradient steps (static).
      count: () int, the rows descended (the first ``count``; default all ``k``); the
        others are returned as they are, with +inf.
      batch_size: rows a device descends together (static; default its whole share).
      n_devices: the first ``n_devices`` of `jax.devices()` share the rows (static).

    Returns:
      ``(y (k, d), g (k,))``: each member's iterate (its start included) of least
      scalarisation without violation, and that scalarisation (the start and +inf if every
      iterate violates).
    """

    def loss(y, weights):
        f_y, cv = evaluate(y)
        g = scalarisation(f_y, weights, lowest, spread, settings.temperature)
        return g + settings.penalty * cv, (g, cv)

    gradients = jax.vmap(jax.value_and_grad(loss, has_aux=True))
    optimiser = optax.adam(settings.learning_rate)

    def step(carry, weights):
        y, state, best, best_g = carry
        (_, (g, cv)), grad = gradients(y, weights)
        better = (cv <= 0) & (g < best_g)  # g and cv of y, before this step
        best, best_g = jnp.where(better[:, None], y, best), jnp.where(better, g, best_g)
        updates, state = optimiser.update(jnp.nan_to_num(grad), state)
        y = jnp.clip(optax.apply_updates(y, updates), lower[None], upper[None])
        return (y, state, best, best_g), None

    def descend(x, weights):
        carry = (x, optimiser.init(x), x, jnp.full(x.shape[:1], jnp.inf, x.dtype))
        # steps + 1 evaluations: the last iterate's too (its own update is not used), so that
        # the program holds the evaluation's gradient only, not a separate evaluation as well.
        (_, _, best, best_g), _ = jax.lax.scan(
            lambda carry, _: step(carry, weights), carry, length=steps + 1
        )
        return best, best_g

    k = x.shape[0]
    count = k if count is None else count
    batch_size = batch_size or -(-k // n_devices)
    rows = sharding.padded_length(k, batch_size * n_devices)

    def on_each_device(x, weights, row):
        mine = jnp.sum(row < count)  # the block's first rows: its rows ascend
        untouched = (x, jnp.full(x.shape[:1], jnp.inf, x.dtype))
        return sharding.batch_loop(descend, (x, weights), mine, batch_size, untouched)

    grid = sharding.mesh(n_devices)
    y, g = sharding.map_dealt(on_each_device, grid, (x, weights), rows)
    descended = jnp.arange(k) < count  # not the rest of a device's last batch
    return jnp.where(descended[:, None], y, x), jnp.where(descended, g, jnp.inf)


def ascend_hypervolume(
    evaluate: Callable[[jax.Array], tuple[jax.Array, jax.Array]],
    x: jax.Array,
    lower: jax.Array,
    upper: jax.Array,
    lowest: jax.Array,
    spread: jax.Array,
    learning_rate: jax.Array,
    penalty: jax.Array,
    steps: int,
    *,
    count: jax.Array | None = None,
    n_devices: int = 1,
) -> jax.Array:
    """The members moved together up their front's hypervolume by adam.

    The loss is ``−HV(f̂) + ρ Σ cv`` with ``f̂ = (f − lowest) / spread`` of the members
    without violation (a violating member counts as at the reference, so only the penalty
    moves it) and the reference `REFERENCE` in each objective. Each step evaluates every
    member once, under `jax.vjp`: the rows are dealt out over ``n_devices`` devices
    (`hexjax.runtime.sharding`), each device gathers every row's objectives (``all_gather``), takes
    the volume's gradient and pulls its own rows' share back through their evaluations.

    Args:
      evaluate: ``y (d,) -> (f (m,), cv ())``, differentiable (objectives minimised, cv >= 0).
      x: (k, d) the members.
      lower, upper: (d,) box bounds.
      lowest, spread: (m,) the objectives' normalisation (spread > 0).
      learning_rate: () adam's, in decision units.
      penalty: () ρ, on the constraint violation.
      steps: gradient steps (static).
      count: () int, the members (the first ``count`` rows; default all ``k``); the other
        rows neither count in the volume nor move.
      n_devices: the first ``n_devices`` of `jax.devices()` share the rows (static).

    Returns:
      (k, d): each member's last iterate without violation (its start if none).
    """
    k = x.shape[0]
    count = k if count is None else count
    reference = jnp.full(lowest.shape, REFERENCE, x.dtype)
    gradient_of_volume = jax.grad(dominated_volume)
    optimiser = optax.adam(learning_rate)

    def on_each_device(x, row):
        member = row < count

        def step(carry, _):
            y, state, kept = carry
            (f, cv), pull_back = jax.vjp(jax.vmap(evaluate), y)
            counted = member & (cv <= 0)
            f_hat = jnp.where(counted[:, None], (f - lowest[None]) / spread[None], reference[None])
            every = jax.lax.all_gather(f_hat, sharding.AXIS, tiled=True)
            mine = jax.lax.dynamic_slice_in_dim(
                gradient_of_volume(every, reference),
                jax.lax.axis_index(sharding.AXIS) * y.shape[0],
                y.shape[0],
            )
            (grad,) = pull_back((-mine / spread[None], jnp.where(member, penalty, 0.0)))
            kept = jnp.where(counted[:, None], y, kept)
            updates, state = optimiser.update(jnp.nan_to_num(grad), state)
            y = jnp.clip(optax.apply_updates(y, updates), lower[None], upper[None])
            return (y, state, kept), None

        # steps + 1 evaluations: the last iterate's too (its own update is not used).
        (_, _, kept), _ = jax.lax.scan(step, (x, optimiser.init(x), x), length=steps + 1)
        return kept

    rows = sharding.padded_length(k, n_devices)
    return sharding.map_dealt(on_each_device, sharding.mesh(n_devices), (x,), rows)
