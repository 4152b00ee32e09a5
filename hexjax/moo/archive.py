"""The repository of MOPSO (`hexjax.moo.mopso`): constraint domination, archive update, leaders.

A fixed-capacity buffer of mutually non-dominated points with a validity mask
(`Repository`), kept by one of two archives (`ARCHIVES`):

- ``"grid"``, Coello's adaptive grid (Coello et al. 2004, as the Yarpiz MATLAB code that the
  thesis used): leaders drawn by roulette over grid cells (sparser cells likelier), crowded
  cells thinned by roulette when the repository is full.
- ``"crowding"``, the archive of MOPSO-CD (Raquel and Naval 2005): a full repository loses
  its most crowded member (NSGA-II's crowding distance) one at a time, and leaders are drawn
  uniformly from its least crowded ``leader_fraction``.

Dominance is Deb's constraint domination (`constrained_dominates`). Pure functions of
fixed-size arrays; the archive's hyperparameters come in as arguments.
"""

from typing import NamedTuple

import jax
import jax.numpy as jnp

from hexjax.moo.problem import Points

__all__ = [
    "ARCHIVES",
    "Repository",
    "constrained_dominates",
    "crowding_distance",
    "nondominated_mask",
    "select_leaders",
    "update_repository",
]

ARCHIVES = ("grid", "crowding")


class Repository(NamedTuple):
    """Fixed-capacity archive of mutually non-dominated points."""

    members: Points  # (n_repository, ...) ; rows where ``valid`` is False are stale
    cell: jax.Array  # (n_repository, m) int32 grid cell per objective, 0 .. n_grid + 1
    valid: jax.Array  # (n_repository,) bool, which rows hold members


def constrained_dominates(
    fa: jax.Array, cva: jax.Array, fb: jax.Array, cvb: jax.Array
) -> jax.Array:
    """Whether a dominates b under Deb's constraint domination.

    Args:
      fa: (m,) objectives of a, minimised.
      cva: () total constraint violation of a (<= 0 means feasible).
      fb: (m,) objectives of b.
      cvb: () violation of b.

    Returns:
      () bool: Pareto dominance if both are feasible, otherwise ``cva < cvb`` (feasible
      beats infeasible; the smaller violation wins between infeasible ones).
    """
    pareto = jnp.all(fa <= fb) & jnp.any(fa < fb)
    return jnp.where((cva <= 0) & (cvb <= 0), pareto, cva < cvb)


def _dominance_matrix(f: jax.Array, cv: jax.Array) -> jax.Array:
    """(k, k) bool, ``[a, b]`` = a dominates b, for points ``f (k, m)``, ``cv (k,)``."""
    rows = jax.vmap(constrained_dominates, in_axes=(0, 0, None, None))
    return jax.vmap(rows, in_axes=(None, None, 0, 0), out_axes=1)(f, cv, f, cv)


def nondominated_mask(f: jax.Array, cv: jax.Array) -> jax.Array:
    """Which points no other point dominates (constraint domination).

    Args:
      f: (k, m) objectives, minimised.
      cv: (k,) total constraint violation.

    Returns:
      (k,) bool; exact duplicates are all kept.
    """
    return ~jnp.any(_dominance_matrix(f, cv), axis=0)


def _first_occurrences(points: Points, valid: jax.Array) -> jax.Array:
    """(k,) bool: valid rows whose (f, cv) no earlier valid row repeats exactly."""
    same = jnp.all(points.f[:, None, :] == points.f[None, :, :], axis=-1)
    same = same & (points.cv[:, None] == points.cv[None, :])
    k = valid.shape[0]
    earlier = jnp.arange(k)[None, :] < jnp.arange(k)[:, None]
    return valid & ~jnp.any(same & earlier & valid[None, :], axis=1)


def _grid_cells(f: jax.Array, valid: jax.Array, n_grid: int, alpha: float) -> jax.Array:
    """Adaptive-grid cell of each point per objective.

    The grid spans the valid points' range inflated by ``alpha`` times the range on either
    side, ``n_grid`` equal cells per objective; cell 0 lies below it and ``n_grid + 1`` at
    or above its top (where a zero range puts everything).

    Args:
      f: (k, m) objectives.
      valid: (k,) bool, points that set the grid bounds.
      n_grid: cells per objective.
      alpha: inflation.

    Returns:
      (k, m) int32 cell indices in ``0 .. n_grid + 1``.
    """
    lowest = jnp.min(jnp.where(valid[:, None], f, jnp.inf), axis=0)
    highest = jnp.max(jnp.where(valid[:, None], f, -jnp.inf), axis=0)
    spread = highest - lowest
    bottom = lowest - alpha * spread
    width = (1 + 2 * alpha) * spread / n_grid
    index = jnp.floor((f - bottom[None, :]) / width[None, :]) + 1
    return jnp.where(jnp.isnan(index), n_grid + 1, jnp.clip(index, 0, n_grid + 1)).astype(jnp.int32)


def _same_cell(cell: jax.Array) -> jax.Array:
    """(k, k) bool, whether two points share a grid cell; ``cell (k, m)``."""
    return jnp.all(cell[:, None, :] == cell[None, :, :], axis=-1)


def _cell_counts(same_cell: jax.Array, valid: jax.Array) -> jax.Array:
    """(k,) ints: how many members share each point's grid cell; ``same_cell`` from
    `_same_cell`, ``valid (k,)`` the current members."""
    return jnp.sum(same_cell & valid[None, :], axis=1)


def _cell_roulette_logits(count: jax.Array, valid: jax.Array, pressure: jax.Array) -> jax.Array:
    """Log-probabilities of picking each member by the two-stage grid roulette.

    The MATLAB code picks an occupied cell with probability ∝ ``exp(pressure · count)``,
    then a uniform member of it; a member's probability is therefore ∝
    ``exp(pressure · count) / count``, which is sampled here in one draw.

    Args:
      count: (k,) members in each point's cell, from `_cell_counts`.
      valid: (k,) bool, current members.
      pressure: () ``-beta`` for leader selection, ``+gamma`` for deletion.

    Returns:
      (k,) unnormalised logits, -inf for non-members.
    """
    return jnp.where(valid, pressure * count - jnp.log(jnp.maximum(count, 1)), -jnp.inf)


def _truncate(
    key: jax.Array, same_cell: jax.Array, valid: jax.Array, capacity: int, gamma: jax.Array
) -> jax.Array:
    """Deletes members one at a time by crowded-cell roulette until ``capacity`` remain.

    As the MATLAB code's ``DeleteOneRepMemebr`` loop: cell counts shrink with each
    deletion, the grid itself is not recomputed. The counts are kept up to date, one column
    of ``same_cell`` a deletion, not summed again: O(k) a deletion, not O(k²).

    Args:
      key: PRNG key.
      same_cell: (k, k) bool from `_same_cell`.
      valid: (k,) bool, current members.
      capacity: members to keep at most.
      gamma: deletion pressure.

    Returns:
      (k,) bool, the members that remain.
    """

    def over_capacity(carry):
        return jnp.sum(carry[1]) > capacity

    def delete_one(carry):
        key, valid, count = carry
        key, draw = jax.random.split(key)
        victim = jax.random.categorical(draw, _cell_roulette_logits(count, valid, gamma))
        return key, valid.at[victim].set(False), count - same_cell[:, victim]

    carry = (key, valid, _cell_counts(same_cell, valid))
    return jax.lax.while_loop(over_capacity, delete_one, carry)[1]


def crowding_distance(f: jax.Array, valid: jax.Array) -> jax.Array:
    """NSGA-II crowding distance of the valid points (Deb et al. 2002).

    Per objective, the valid points sorted; each interior one gets the gap between its two
    neighbours over the objective's range, the two extremes +inf; summed over objectives.

    Args:
      f: (k, m) objectives.
      valid: (k,) bool, the points that count.

    Returns:
      (k,) distances, +inf at any extreme, -inf for invalid rows.
    """
    k = f.shape[0]
    n = jnp.sum(valid)
    order = jnp.argsort(jnp.where(valid[:, None], f, jnp.inf), axis=0)  # invalid rows last
    ranked = jnp.take_along_axis(f, order, axis=0)
    span = ranked[jnp.maximum(n - 1, 0)] - ranked[0]
    gaps = (ranked[2:] - ranked[:-2]) / jnp.where(span > 0, span, 1.0)[None, :]
    position = jnp.arange(k)[:, None]
    gaps = jnp.concatenate([jnp.zeros_like(gaps[:1]), gaps, jnp.zeros_like(gaps[:1])])
    extreme = (position == 0) | (position == n - 1)
    contribution = jnp.where(extreme, jnp.inf, jnp.where(position < n, gaps, 0.0))
    distance = jnp.zeros(k, f.dtype).at[order.ravel()].add(contribution.ravel())
    return jnp.where(valid, distance, -jnp.inf)


def _truncate_crowded(f: jax.Array, valid: jax.Array, capacity: int) -> jax.Array:
    """Deletes the most crowded member, crowding recomputed, until ``capacity`` remain.

    Args:
      f: (k, m) objectives.
      valid: (k,) bool, current members.
      capacity: members to keep at most.

    Returns:
      (k,) bool, the members that remain.
    """

    def delete_one(valid):
        distance = crowding_distance(f, valid)
        return valid.at[jnp.argmin(jnp.where(valid, distance, jnp.inf))].set(False)

    return jax.lax.while_loop(lambda v: jnp.sum(v) > capacity, delete_one, valid)


def update_repository(
    key: jax.Array,
    repository: Repository,
    swarm: Points,
    *,
    archive: str,
    n_grid: jax.Array,
    alpha: jax.Array,
    gamma: jax.Array,
) -> Repository:
    """Repository ∪ swarm → non-dominated, deduplicated, regridded, thinned to capacity.

    Exact duplicates (same objectives and violation) keep their first occurrence, so an
    existing member wins over a swarm copy of it.

    Args:
      key: PRNG key (the grid archive's deletion roulette).
      repository: the current repository.
      swarm: the new candidates.
      archive: one of `ARCHIVES` (static).
      n_grid: grid cells per objective.
      alpha: grid inflation, fraction of the range per side.
      gamma: deletion pressure of the grid archive (crowded cells likelier).
    """
    capacity = repository.valid.shape[0]
    merged = jax.tree.map(lambda a, b: jnp.concatenate([a, b]), repository.members, swarm)
    valid = jnp.concatenate([repository.valid, jnp.ones(swarm.cv.shape, bool)])
    # Stale rows get infinite violation, so they dominate nothing.
    nondominated = nondominated_mask(merged.f, jnp.where(valid, merged.cv, jnp.inf))
    valid = _first_occurrences(merged, valid & nondominated)
    cell = _grid_cells(merged.f, valid, n_grid, alpha)
    if archive == "grid":
        valid = _truncate(key, _same_cell(cell), valid, capacity, gamma)
    else:
        valid = _truncate_crowded(merged.f, valid, capacity)
    rows = jnp.argsort(~valid, stable=True)[:capacity]
    return Repository(jax.tree.map(lambda a: a[rows], merged), cell[rows], valid[rows])


def select_leaders(
    key: jax.Array,
    repository: Repository,
    n: int,
    *,
    archive: str,
    beta: jax.Array,
    leader_fraction: jax.Array,
) -> jax.Array:
    """(n, d) leaders, one per particle: by sparse-cell roulette over the repository (grid),
    or uniformly among its ``leader_fraction`` least crowded members (crowding).

    Args:
      key: PRNG key.
      repository: the repository to draw from.
      n: leaders to draw.
      archive: one of `ARCHIVES` (static).
      beta: leader selection pressure of the grid archive (sparse cells likelier).
      leader_fraction: the least crowded share the crowding archive draws leaders from.
    """
    if archive == "grid":
        same_cell = _same_cell(repository.cell)
        logits = _cell_roulette_logits(
            _cell_counts(same_cell, repository.valid), repository.valid, -beta
        )
        return repository.members.x[jax.random.categorical(key, logits, shape=(n,))]
    distance = crowding_distance(repository.members.f, repository.valid)
    size = jnp.sum(repository.valid)
    top = jnp.maximum(jnp.ceil(leader_fraction * size), 1).astype(jnp.int32)
    ranks = jax.random.randint(key, (n,), 0, top)
    return repository.members.x[jnp.argsort(-distance, stable=True)[ranks]]
