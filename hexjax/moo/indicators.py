"""Quality indicators of a Pareto front: its hypervolume, exact and differentiable (JAX); and
the round-off rule by which an objective on a front, or a figure over a grid, is constant."""

import jax
import jax.numpy as jnp
import numpy as np

__all__ = [
    "dominated_volume",
    "flat_value",
    "hypervolume",
    "is_constant",
    "least_and_range",
    "normalized_hypervolume",
]

# An objective whose values on a front differ by at most this share of their magnitude is
# constant but for round-off: scaling it to [0, 1] would weigh its noise like a trade-off (and
# a colour scale over a grid of such values would draw the noise as structure).
CONSTANT_RTOL = 1e-9


def _dominated_area(points: jax.Array, reference: jax.Array) -> jax.Array:
    """() area dominated by ``points (k, 2)`` (minimised, each at most ``reference (2,)``)."""
    order = jnp.argsort(points[:, 0])
    x, y = points[order, 0], points[order, 1]
    lowest_y = jax.lax.cummin(y)
    widths = jnp.diff(jnp.append(x, reference[0]))
    return jnp.sum(widths * (reference[1] - lowest_y))


def dominated_volume(points: jax.Array, reference: jax.Array) -> jax.Array:
    """() volume dominated by ``points (k, m)`` (minimised, m = 2 or 3) up to ``reference (m,)``.

    Exact and differentiable almost everywhere (where no two points tie in an objective): a
    coordinate beyond the reference is clipped to it, so such a point adds nothing and gets
    no gradient. For three objectives the volume is sliced along the first one, each slice
    the area of the points at or below it in the other two (O(k² log k), every slice at once:
    fine for a repository of a few hundred).
    """
    points = jnp.minimum(points, reference[None])
    if points.shape[1] == 2:
        return _dominated_area(points, reference)
    if points.shape[1] != 3:
        raise ValueError(f"hypervolume of {points.shape[1]} objectives: 2 or 3")
    order = jnp.argsort(points[:, 0])
    points = points[order]
    heights = jnp.diff(jnp.append(points[:, 0], reference[0]))
    below = jnp.arange(points.shape[0])[None, :] <= jnp.arange(points.shape[0])[:, None]
    # Slice i holds the first i + 1 points; the others moved to the reference add nothing.
    slices = jnp.where(below[..., None], points[None, :, 1:], reference[None, None, 1:])
    areas = jax.vmap(_dominated_area, (0, None))(slices, reference[1:])
    return jnp.sum(heights * areas)


def hypervolume(points: np.ndarray, reference: np.ndarray) -> float:
    """`dominated_volume` of a finished front ``points (k, m)``, as a float."""
    points, reference = np.asarray(points, float), np.asarray(reference, float)
    if points.shape[1] not in (2, 3):
        raise ValueError(f"hypervolume of {points.shape[1]} objectives: 2 or 3")
    if points.shape[0] == 0:
        return 0.0
    return float(dominated_volume(jnp.asarray(points), jnp.asarray(reference)))


def is_constant(values: np.ndarray, axis: int | None = None) -> np.ndarray:
    """Whether ``values`` are constant up to round-off along ``axis`` (None: all of them):
    their range at most `CONSTANT_RTOL` of their largest magnitude. Non-empty; NaN-free."""
    lowest, highest = np.min(values, axis=axis), np.max(values, axis=axis)
    magnitude = np.maximum(np.abs(lowest), np.abs(highest))
    return highest - lowest <= CONSTANT_RTOL * magnitude


def flat_value(values: np.ndarray) -> float | None:
    """The one value of ``values`` constant up to round-off (`is_constant`) over their finite
    entries, their median; None where they vary or none is finite."""
    finite = np.asarray(values, float)[np.isfinite(values)]
    return float(np.median(finite)) if finite.size and is_constant(finite) else None


def least_and_range(front: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(lowest, spread)``, each (m,): each objective's least value on a front (k, m), k ≥ 1,
    and its range; 1 for an objective constant up to round-off (`is_constant`), so that
    ``(front - lowest) / spread`` keeps it at 0 rather than scaling its noise to [0, 1]."""
    lowest, highest = front.min(axis=0), front.max(axis=0)
    return lowest, np.where(is_constant(front, axis=0), 1.0, highest - lowest)


def normalized_hypervolume(front: np.ndarray, margin: float = 0.1) -> float:
    """Hypervolume of a front scaled to its own ideal–nadir box, reference ``1 + margin``.

    Comparable across problems of different units and scales: 0 for an empty front, at most
    ``(1 + margin)^m``. A degenerate objective (one value) is scaled by 1 (`least_and_range`).
    """
    front = np.asarray(front, float)
    if front.shape[0] == 0:
        return 0.0
    lowest, spread = least_and_range(front)
    return hypervolume((front - lowest) / spread, np.full(front.shape[1], 1.0 + margin))
