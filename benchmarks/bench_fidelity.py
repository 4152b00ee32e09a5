"""Low-fidelity evaluation (SPEC §8.1) against full fidelity, by rule and point count.

    python benchmarks/bench_fidelity.py [--candidates 300] [--interval 0.05 1.0] [--reference 1000]

Random candidates of the thesis case (intervals drawn from ``--interval``, s: short ones come
near the servo limits) are evaluated at ``--reference`` uniform samples and by each rule:
Gauss–Legendre with k nodes a knot span (constraints at the nodes and the inner knots, as
`hexjax.planning.candidate.evaluate_quadrature`) and uniform samples. Prints, per rule, the largest
relative error of path length and mean |τ|, the candidates whose feasibility differs, and per
constraint the largest amount by which the rule's least margin exceeds the reference's.
"""

import argparse

import jax
import jax.numpy as jnp
import numpy as np

jax.config.update("jax_enable_x64", True)

from hexjax.config import convert, load_config  # noqa: E402
from hexjax.planning import trajectory  # noqa: E402  (after x64 is on)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/thesis.yaml")
    parser.add_argument("--candidates", type=int, default=300)
    parser.add_argument("--interval", type=float, nargs=2, default=(0.05, 1.0))
    parser.add_argument("--reference", type=int, default=1000)
    parser.add_argument("--nodes", type=int, nargs="+", default=[2, 3, 4, 5, 6, 8])
    parser.add_argument("--uniform", type=int, nargs="+", default=[25, 50, 100])
    args = parser.parse_args()

    config = load_config(args.config)
    model, limits = convert.model(config), convert.motion_limits(config)
    spec = config.planner
    start, end = jnp.asarray(spec.start.array()), jnp.asarray(spec.target.array())
    lower, upper = trajectory.decision_bounds(spec.increment, tuple(args.interval))
    shape = (args.candidates, trajectory.N_DECISION)
    decisions = jnp.asarray(np.random.default_rng(0).uniform(lower, upper, shape))
    length = limits.pose.characteristic_length

    def least(motion):
        return jnp.stack([jnp.min(m) for m in trajectory.margins(model, limits, motion)])

    def uniform(decision, n):
        motion = trajectory.evaluate_motion(model, trajectory.decode(decision, start, end), n)
        return trajectory.objectives(motion, length), least(motion)

    def quadrature(decision, k):
        spline = trajectory.decode(decision, start, end)
        motion, weights = trajectory.low_fidelity_motion(model, spline, k)
        f = trajectory.quadrature_objectives(motion, weights, spline.knots[-1], length)
        return f, least(motion)

    def run(rule, n):
        f, m = jax.jit(jax.lax.map, static_argnums=0)(lambda d: rule(d, n), decisions)
        return np.asarray(f), np.asarray(m)

    f_ref, m_ref = run(uniform, args.reference)
    feasible = np.all(m_ref > 0, axis=1)
    print(
        f"{args.candidates} candidates, intervals {args.interval} s, {feasible.sum()} feasible "
        f"at {args.reference} samples"
    )
    rules = [("Gauss-Legendre", quadrature, k, 5 + 6 * k) for k in args.nodes]
    rules += [("uniform", uniform, n, n) for n in args.uniform]
    for label, rule, n, points in rules:
        f, m = run(rule, n)
        error = np.max(np.abs(f - f_ref) / np.abs(f_ref), axis=0)
        flips = int(np.sum(np.all(m > 0, axis=1) != feasible))
        optimism = np.max(m - m_ref, axis=0)
        print(
            f"{label} {n} ({points} instants): path length {error[1]:.1e}, mean |τ| "
            f"{error[2]:.1e}, feasibility differs for {flips}; margin over-estimate "
            + ", ".join(
                f"{name} {value:.1e}"
                for name, value in zip(trajectory.Margins._fields, optimism, strict=True)
            )
        )


if __name__ == "__main__":
    main()
