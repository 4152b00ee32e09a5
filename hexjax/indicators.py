"""Quality indicators of a Pareto front (numpy, on a finished front)."""

import numpy as np

__all__ = ["hypervolume", "normalized_hypervolume"]


def _hypervolume_2d(points: np.ndarray, reference: np.ndarray) -> float:
    """Area dominated by ``points (k, 2)`` (minimised) and bounded by ``reference (2,)``."""
    points = points[np.all(points < reference, axis=1)]
    if points.size == 0:
        return 0.0
    points = points[np.argsort(points[:, 0], kind="stable")]
    best_y = np.minimum.accumulate(points[:, 1])
    right = np.append(points[1:, 0], reference[0])
    return float(np.sum((right - points[:, 0]) * (reference[1] - best_y)))


def hypervolume(points: np.ndarray, reference: np.ndarray) -> float:
    """Volume dominated by ``points (k, m)`` (minimised, m = 2 or 3) up to ``reference (m,)``.

    Exact: for three objectives, slices along the first one, each the 2-D area of the points
    at or below it (O(k² log k), fine for a repository of a few hundred).
    """
    points, reference = np.asarray(points, float), np.asarray(reference, float)
    points = points[np.all(points < reference, axis=1)]
    if points.shape[1] == 2:
        return _hypervolume_2d(points, reference)
    if points.shape[1] != 3:
        raise ValueError(f"hypervolume of {points.shape[1]} objectives: 2 or 3")
    levels = np.unique(points[:, 0])
    tops = np.append(levels[1:], reference[0])
    return float(
        sum(
            (top - level) * _hypervolume_2d(points[points[:, 0] <= level, 1:], reference[1:])
            for level, top in zip(levels, tops, strict=True)
        )
    )


def normalized_hypervolume(front: np.ndarray, margin: float = 0.1) -> float:
    """Hypervolume of a front scaled to its own ideal–nadir box, reference ``1 + margin``.

    Comparable across problems of different units and scales: 0 for an empty front, at most
    ``(1 + margin)^m``. A degenerate objective (one value) is scaled by 1.
    """
    front = np.asarray(front, float)
    if front.shape[0] == 0:
        return 0.0
    lowest, highest = front.min(axis=0), front.max(axis=0)
    spread = np.where(highest > lowest, highest - lowest, 1.0)
    return hypervolume((front - lowest) / spread, np.full(front.shape[1], 1.0 + margin))
