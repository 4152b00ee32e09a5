"""MOPSO-CD (Raquel & Naval 2005) in NumPy: a peer of hexjax's MOPSO for the benchmarks.

pymoo has no MOPSO-CD, so this is written from the paper: an archive of non-dominated
solutions truncated by NSGA-II's crowding distance (the most crowded member leaves first),
leaders drawn uniformly from the least crowded 10 % of the archive, the velocity update
`v ← w v + r1 (pbest − x) + r2 (leader − x)` with w = 0.4, positions clamped at the bounds
with the velocity reversed, Coello's decreasing one-coordinate mutation, and a personal best
replaced when the new position dominates it (a coin flip when neither dominates).
Constraints by constraint domination, as hexjax's MOPSO: feasible beats infeasible, lower
total violation beats higher. The swarm is evaluated in one call per iteration
(`evaluate(X (n, d)) -> (F (n, m), CV (n,))`, the same jitted function hexjax's MOPSO runs).
"""

from collections.abc import Callable

import numpy as np

Evaluate = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


def dominates(fa: np.ndarray, cva: np.ndarray, fb: np.ndarray, cvb: np.ndarray) -> np.ndarray:
    """Constraint domination of a over b, elementwise over leading axes; f (..., m), cv (...)."""
    pareto = np.all(fa <= fb, axis=-1) & np.any(fa < fb, axis=-1)
    both_feasible = (cva <= 0) & (cvb <= 0)
    return np.where(both_feasible, pareto, (cva < cvb) & ~(both_feasible))


def crowding_distance(f: np.ndarray) -> np.ndarray:
    """(k,) NSGA-II crowding distance of objective vectors f (k, m); inf at the extremes."""
    k, m = f.shape
    distance = np.zeros(k)
    if k <= 2:
        return np.full(k, np.inf)
    for j in range(m):
        order = np.argsort(f[:, j])
        span = f[order[-1], j] - f[order[0], j]
        distance[order[[0, -1]]] = np.inf
        if span > 0:
            distance[order[1:-1]] += (f[order[2:], j] - f[order[:-2], j]) / span
    return distance


def _non_dominated(f: np.ndarray, cv: np.ndarray) -> np.ndarray:
    """(k,) bool, the points no other point constraint-dominates."""
    beaten = dominates(f[:, None], cv[:, None], f[None, :], cv[None, :])  # [i, j]: i beats j
    return ~np.any(beaten, axis=0)


def _truncate(f: np.ndarray, capacity: int) -> np.ndarray:
    """Indices of the `capacity` points kept, the most crowded removed one at a time."""
    keep = np.arange(len(f))
    while len(keep) > capacity:
        keep = np.delete(keep, np.argmin(crowding_distance(f[keep])))
    return keep


def run(
    evaluate: Evaluate,
    lower: np.ndarray,
    upper: np.ndarray,
    n_particles: int,
    n_archive: int,
    n_iterations: int,
    seed: int,
    w: float = 0.4,
    mu: float = 0.1,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """MOPSO-CD with `n_particles × (n_iterations + 1)` evaluations.

    Returns:
      the final archive `(X (k, d), F (k, m), CV (k,))` and the number of evaluations.
    """
    rng = np.random.default_rng(seed)
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    n, d = n_particles, lower.size
    x = rng.uniform(lower, upper, (n, d))
    v = np.zeros_like(x)
    f, cv = evaluate(x)
    best_x, best_f, best_cv = x.copy(), f.copy(), cv.copy()
    archive = _non_dominated(f, cv)
    arch_x, arch_f, arch_cv = x[archive], f[archive], cv[archive]
    for it in range(n_iterations):
        crowding = crowding_distance(arch_f)
        top = np.argsort(-crowding)[: max(1, int(np.ceil(0.1 * len(arch_f))))]
        leaders = arch_x[rng.choice(top, n)]
        r1, r2 = rng.random((2, n, d))
        v = w * v + r1 * (best_x - x) + r2 * (leaders - x)
        x = x + v
        outside = (x < lower) | (x > upper)
        x, v = np.clip(x, lower, upper), np.where(outside, -v, v)
        # Coello's mutation: one coordinate of a particle, with a decreasing probability.
        probability = max(1 - it / max(n_iterations - 1, 1), 0.0) ** (1 / mu)
        for i in np.flatnonzero(rng.random(n) < probability):
            j = rng.integers(d)
            reach = probability * (upper[j] - lower[j])
            x[i, j] = rng.uniform(max(x[i, j] - reach, lower[j]), min(x[i, j] + reach, upper[j]))
        f, cv = evaluate(x)
        new_wins = dominates(f, cv, best_f, best_cv)
        old_wins = dominates(best_f, best_cv, f, cv)
        replace = new_wins | (~old_wins & (rng.random(n) < 0.5))
        best_x[replace], best_f[replace], best_cv[replace] = x[replace], f[replace], cv[replace]
        merged_x = np.concatenate([arch_x, x])
        merged_f, merged_cv = np.concatenate([arch_f, f]), np.concatenate([arch_cv, cv])
        keep = _non_dominated(merged_f, merged_cv)
        arch_x, arch_f, arch_cv = merged_x[keep], merged_f[keep], merged_cv[keep]
        kept = _truncate(arch_f, n_archive)
        arch_x, arch_f, arch_cv = arch_x[kept], arch_f[kept], arch_cv[kept]
    return arch_x, arch_f, arch_cv, n * (n_iterations + 1)
