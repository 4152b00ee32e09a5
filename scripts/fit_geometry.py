"""Find default dimensions whose single-axis workspace matches the thesis's bounds.

The thesis's table of dimensions is lost; its workspace (Chapter 3.1) is not:
x, y ±200 mm, z −50…+140 mm, roll/pitch/yaw ±15°. This script searches geometry and limit
values for a design whose `hexjax.workspace.single_axis_bounds` reproduces those bounds:
a vmapped random search over a box of plausible values, then Nelder–Mead from the best few,
minimising the summed squared log-ratio of the 12 scanned bounds to the thesis's.

    python scripts/fit_geometry.py --config configs/thesis.yaml

prints the best parameters in config units (mm, deg) and their bounds.
"""

import argparse

import jax
import jax.numpy as jnp
import numpy as np
from scipy.optimize import minimize

from hexjax.config import load_config
from hexjax.geometry import level_home_height
from hexjax.workspace import PoseLimits, single_axis_bounds

jax.config.update("jax_enable_x64", True)

TARGET = np.array(
    [[-0.200, 0.200], [-0.200, 0.200], [-0.050, 0.140]] + [[-np.radians(15), np.radians(15)]] * 3
)
# name, lo, hi (SI); the search space.
SPACE = [
    ("base_radius", 0.10, 0.40),
    ("platform_radius", 0.08, 0.40),
    ("base_pair_angle", np.radians(5), np.radians(60)),
    ("platform_pair_angle", np.radians(5), np.radians(110)),
    ("crank_length", 0.03, 0.25),
    ("rod_length", 0.15, 0.70),
    ("crank_plane_angle", np.radians(-180), np.radians(180)),
    ("angle_limit", np.radians(40), np.radians(90)),
    ("cone_limit", np.radians(20), np.radians(50)),
]
GEOMETRY_FIELDS = [name for name, *_ in SPACE[:7]]


def _design(geom, x):
    fields = dict(zip(GEOMETRY_FIELDS, x[:7], strict=True))
    g = geom.replace(**fields)
    g = g.replace(home_height=level_home_height(g))
    return g


def loss_fn(geom, threshold, length_ratio, x):
    g = _design(geom, x)
    limits = PoseLimits(x[7], x[8], threshold, length_ratio * x[1])
    bounds = single_axis_bounds(g, limits, n_grid=401, n_bisect=12).bounds
    err = np.log(np.maximum(np.abs(bounds), 1e-6) / np.abs(TARGET))
    return float(np.sum(err**2)), bounds


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/thesis.yaml")
    parser.add_argument("--samples", type=int, default=3000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    config = load_config(args.config)
    geom = config.geometry
    threshold = config.singularity.type2_threshold
    length_ratio = config.characteristic_length / config.geometry_spec.platform_radius

    rng = np.random.default_rng(args.seed)
    lo = np.array([s[1] for s in SPACE])
    hi = np.array([s[2] for s in SPACE])
    candidates = lo + rng.random((args.samples, len(SPACE))) * (hi - lo)
    scored = []
    for x in candidates:
        loss, _ = loss_fn(geom, threshold, length_ratio, x)
        if np.isfinite(loss):
            scored.append((loss, x))
    scored.sort(key=lambda t: t[0])
    best = None
    for loss0, x0 in scored[:5]:
        res = minimize(
            lambda x: loss_fn(geom, threshold, length_ratio, np.clip(x, lo, hi))[0],
            x0,
            method="Nelder-Mead",
            options=dict(maxiter=600, xatol=1e-5, fatol=1e-7),
        )
        print(f"start loss {loss0:.4f} -> {res.fun:.5f}")
        if best is None or res.fun < best.fun:
            best = res
    x = np.clip(best.x, lo, hi)
    _, bounds = loss_fn(geom, threshold, length_ratio, x)
    for (name, *_), v in zip(SPACE, x, strict=True):
        unit, f = ("deg", np.degrees(v)) if "angle" in name else ("mm", v * 1e3)
        print(f"{name}_{unit}: {f:.3f}")
    shown = bounds.copy()
    shown[:3] *= 1e3
    shown[3:] = np.degrees(shown[3:])
    print("bounds (mm, deg):\n", np.round(shown, 2))


if __name__ == "__main__":
    main()
