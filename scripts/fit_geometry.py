"""Find default dimensions whose single-axis workspace matches the thesis's bounds.

The thesis's table of dimensions is lost; its workspace (Chapter 3.1) is not:
x, y ±200 mm, z −50…+140 mm, roll/pitch/yaw ±15°. This script searches geometry and limit
values for a design whose `hexjax.mechanism.workspace.single_axis_bounds` reproduces those bounds:
an elitist evolution strategy whose every generation is one vmapped, jitted call,
minimising the summed squared log-ratio of the 12 scanned bounds to the thesis's, with
penalties that keep the planner's target and the controller's test path inside the limits.

    python scripts/fit_geometry.py --config configs/thesis.yaml

prints the best parameters in config units (mm, deg) and their bounds.
"""

import argparse

import jax
import jax.numpy as jnp
import numpy as np

from hexjax.config import convert, load_config
from hexjax.mechanism.workspace import (
    PoseLimits,
    half_axis_extents,
    pose_margins,
    single_axis_bounds,
)

jax.config.update("jax_enable_x64", True)

TARGET = np.array(
    [[-0.200, 0.200], [-0.200, 0.200], [-0.050, 0.140]] + [[-np.radians(15), np.radians(15)]] * 3
)
# Poses the design must hold with room to spare: the planner's target (thesis Chapter 5.1)
# and the controller's test path (Chapter 5.2, x = y = 100 sin δ mm, z = 40 sin δ mm).
_DELTA = np.linspace(0, 2 * np.pi, 41)
REQUIRED_POSES = np.concatenate(
    [
        np.array([[-0.05, 0.05, -0.02, *np.radians([-4.0, -6.0, -5.0])]]),
        np.stack(
            [0.1 * np.sin(_DELTA), 0.1 * np.sin(_DELTA), 0.04 * np.sin(_DELTA)]
            + [np.zeros_like(_DELTA)] * 3,
            axis=-1,
        ),
    ]
)
REQUIRED_MARGIN = 0.01  # least margin of every limit at the required poses

# name, lo, hi (SI); the search space.
SPACE = [
    ("base_radius", 0.20, 0.80),
    ("platform_radius", 0.20, 0.80),
    ("base_pair_angle", np.radians(5), np.radians(60)),
    ("platform_pair_angle", np.radians(5), np.radians(110)),
    ("crank_length", 0.05, 0.45),
    ("rod_length", 0.20, 1.00),
    ("crank_plane_angle", np.radians(-180), np.radians(180)),
    ("home_height", 0.08, 1.00),
    ("angle_limit", np.radians(40), np.radians(90)),
    ("crank_cone_limit", np.radians(8), np.radians(60)),
    ("platform_cone_limit", np.radians(8), np.radians(60)),
    ("type2_threshold", 0.0, 0.3),
]
GEOMETRY_FIELDS = [name for name, *_ in SPACE[:8]]


def _design(geom, length_ratio, x):
    g = geom.replace(**dict(zip(GEOMETRY_FIELDS, x[:8], strict=True)))
    return g, PoseLimits(x[8], x[9:11], x[11], length_ratio * x[1])


def design_vector(config):
    """The config's own values of the searched parameters, SI, in `SPACE` order."""
    geom = convert.geometry(config)
    values = {name: float(getattr(geom, name)) for name in GEOMETRY_FIELDS}
    values.update(
        angle_limit=config.servo.angle_limit,
        crank_cone_limit=config.joints.crank_cone_limit,
        platform_cone_limit=config.joints.platform_cone_limit,
        type2_threshold=config.singularity.type2_threshold,
    )
    return np.array([values[name] for name, *_ in SPACE])


def _loss(signed):
    """Summed squared log-ratio of the 12 scanned extents to the thesis's, plus a steep
    penalty on any extent more than 6% off (the acceptance band is 10%)."""
    target = np.concatenate([TARGET[:, 0], TARGET[:, 1]])
    err = jnp.log(jnp.maximum(signed / target, 1e-6))
    return jnp.sum(err**2) + 1e3 * jnp.sum(jnp.maximum(jnp.abs(err) - 0.06, 0.0) ** 2)


def batched_loss(geom, length_ratio, n_grid=61, n_bisect=8):
    """jit(vmap) loss of candidates x (n, 12) -> (n,)."""

    def one(x):
        g, limits = _design(geom, length_ratio, x)
        # Scan ranges just past the thesis's: a larger extent scores the same as the range.
        signed, _ = half_axis_extents(g, limits, 0.4, np.radians(40), n_grid, n_bisect)
        margins = jax.vmap(lambda p: jnp.stack(pose_margins(g, limits, p)))(REQUIRED_POSES)
        shortfall = jnp.maximum(REQUIRED_MARGIN - jnp.nan_to_num(margins, nan=-1.0), 0.0)
        return _loss(signed) + 1e3 * jnp.sum(shortfall**2)

    return jax.jit(jax.vmap(one))


def evolve(loss, lo, hi, rng, n_population, n_generations, n_elite=64, start=None, spread=0.1):
    """Elitist evolution strategy over the box [lo, hi]; returns the best candidate found.

    The first population is uniform in the box, or Gaussian around `start` (spread × range);
    the mutation step shrinks geometrically from `spread` to `spread / 20` of the range.
    """
    if start is None:
        population = lo + rng.random((n_population, lo.size)) * (hi - lo)
    else:
        noise = spread * (hi - lo) * rng.standard_normal((n_population - 1, lo.size))
        population = np.clip(np.concatenate([start[None], start + noise]), lo, hi)
    best_x, best_f = None, np.inf
    for generation in range(n_generations):
        f = np.asarray(loss(jnp.asarray(population)))
        f = np.where(np.isfinite(f), f, np.inf)
        order = np.argsort(f)
        if f[order[0]] < best_f:
            best_x, best_f = population[order[0]], f[order[0]]
        print(f"generation {generation:3d}: best loss {best_f:.5f}", flush=True)
        elites = population[order[:n_elite]]
        step = spread * 0.05 ** (generation / max(n_generations - 1, 1))
        parents = elites[rng.integers(0, n_elite, n_population - n_elite)]
        children = parents + step * (hi - lo) * rng.standard_normal(parents.shape)
        population = np.clip(np.concatenate([elites, children]), lo, hi)
    return best_x


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/thesis.yaml")
    parser.add_argument("--samples", type=int, default=256, help="population size")
    parser.add_argument("--generations", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--refine", action="store_true", help="start around the config's own design, not at random"
    )
    args = parser.parse_args()
    config = load_config(args.config)
    geom = convert.geometry(config)
    length_ratio = config.characteristic_length / config.geometry.platform_radius

    lo = np.array([s[1] for s in SPACE])
    hi = np.array([s[2] for s in SPACE])
    loss = batched_loss(geom, length_ratio)
    rng = np.random.default_rng(args.seed)
    if args.refine:
        x = evolve(
            loss,
            lo,
            hi,
            rng,
            args.samples,
            args.generations,
            start=design_vector(config),
            spread=0.02,
        )
    else:
        x = evolve(loss, lo, hi, rng, args.samples, args.generations)
    g, limits = _design(geom, length_ratio, jnp.asarray(x))
    bounds = single_axis_bounds(g, limits).bounds
    for (name, *_), v in zip(SPACE, x, strict=True):
        if name == "type2_threshold":
            print(f"{name}: {v:.4f}")
            continue
        unit, f = (
            ("deg", np.degrees(v)) if ("angle" in name or "limit" in name) else ("mm", v * 1e3)
        )
        print(f"{name}_{unit}: {f:.3f}")
    print("limited by:", single_axis_bounds(g, limits).limited_by.tolist())
    shown = bounds.copy()
    shown[:3] *= 1e3
    shown[3:] = np.degrees(shown[3:])
    print("bounds (mm, deg):\n", np.round(shown, 2))


if __name__ == "__main__":
    main()
