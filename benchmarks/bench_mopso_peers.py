"""Hypervolume of hexjax's MOPSO against pymoo's NSGA-II, MOPSO-CD and CMOPSO at equal
evaluations.

All optimisers see the same JAX problem (pymoo's through one jitted, vmapped evaluation);
pymoo 0.6.2 supplies NSGA-II, MOPSO-CD (`pymoo.algorithms.moo.mopso_cd`), CMOPSO
(`pymoo.algorithms.moo.cmopso`), the reference fronts and the hypervolume indicator (reference
point 1.1 in every objective). MOPSO's seconds include its one compilation per problem.

    python benchmarks/bench_mopso_peers.py [--particles 100] [--iterations 200] [--seeds 5]
        [--archive grid|crowding]
"""

import argparse
import time

import jax
import jax.numpy as jnp
import numpy as np
from pymoo.algorithms.moo.cmopso import CMOPSO
from pymoo.algorithms.moo.mopso_cd import MOPSO_CD
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.problem import Problem as PymooProblem
from pymoo.indicators.hv import HV
from pymoo.optimize import minimize
from pymoo.problems import get_problem
from pymoo.util.ref_dirs import get_reference_directions

jax.config.update("jax_enable_x64", True)

from hexjax.moo import mopso  # noqa: E402
from hexjax.moo import standard_problems as problems  # noqa: E402  (after x64 is on)

N_ZDT = 30  # variables, as in Zitzler, Deb & Thiele (2000)
N_DTLZ2 = 12  # variables for 3 objectives, as in Deb et al. (2002)


PROBLEMS = {
    "zdt1": problems.zdt("zdt1", N_ZDT),
    "zdt2": problems.zdt("zdt2", N_ZDT),
    "zdt3": problems.zdt("zdt3", N_ZDT),
    "dtlz2": problems.dtlz2(N_DTLZ2),
}


def reference_front(name: str) -> np.ndarray:
    if name == "dtlz2":
        directions = get_reference_directions("das-dennis", 3, n_partitions=12)
        return get_problem(name, n_var=N_DTLZ2, n_obj=3).pareto_front(directions)
    return get_problem(name).pareto_front()


class JaxProblem(PymooProblem):
    """A `mopso.Problem` as a pymoo problem, evaluated by one jitted, vmapped call."""

    def __init__(self, problem: mopso.Problem, n_obj: int):
        super().__init__(
            n_var=problem.lower.shape[0],
            n_obj=n_obj,
            xl=np.asarray(problem.lower),
            xu=np.asarray(problem.upper),
        )
        self.batch = numpy_batch(problem)

    def _evaluate(self, x, out, *args, **kwargs):
        out["F"] = self.batch(x)[0]


def numpy_batch(problem: mopso.Problem):
    """`X (n, d) -> (F (n, m), CV (n,))` as NumPy arrays, one jitted, vmapped call."""
    evaluate = jax.jit(jax.vmap(lambda x: problem.evaluate(problem.data, x)))
    return lambda x: tuple(np.asarray(a) for a in evaluate(jnp.asarray(x)))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--particles", type=int, default=100)
    parser.add_argument("--repository", type=int, default=100)
    parser.add_argument("--iterations", type=int, default=200)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--archive", choices=mopso.ARCHIVES, default="grid", help="MOPSO archive")
    args = parser.parse_args()

    peers = {"NSGA-II": NSGA2, "MOPSO-CD": MOPSO_CD, "CMOPSO": CMOPSO}
    print(
        f"MOPSO ({args.archive} archive) {args.particles} particles x {args.iterations} "
        f"iterations, repository {args.repository}; pymoo's {', '.join(peers)} population "
        f"{args.particles}, same evaluations"
    )
    names = ["MOPSO", *peers]
    print(
        f"{'problem':8} {'evals':>7} {'front HV':>9}"
        + "".join(f" {name + ' HV':>17}" for name in names)
        + f" {'MOPSO/best':>10}"
        + "".join(f" {name + ' s':>10}" for name in names)
    )
    for name, problem in PROBLEMS.items():
        front = reference_front(name)
        indicator = HV(ref_point=np.full(front.shape[1], 1.1))
        pymoo_problem = JaxProblem(problem, front.shape[1])
        scores = {k: [] for k in names}
        seconds = dict.fromkeys(names, 0.0)
        for seed in range(args.seeds):
            start = time.perf_counter()
            result = mopso.run(
                problem,
                jax.random.key(seed),
                args.particles,
                args.repository,
                args.iterations,
                archive=args.archive,
            )
            seconds["MOPSO"] += time.perf_counter() - start
            scores["MOPSO"].append(indicator(result.F))
            for peer, algorithm in peers.items():
                start = time.perf_counter()
                found = minimize(
                    pymoo_problem,
                    algorithm(pop_size=args.particles),
                    ("n_eval", result.evaluations),
                    seed=seed,
                )
                seconds[peer] += time.perf_counter() - start
                scores[peer].append(indicator(found.F))
        means = {k: np.mean(s) for k, s in scores.items()}
        ratio = means["MOPSO"] / max(means[peer] for peer in peers)
        print(
            f"{name:8} {result.evaluations:7d} {indicator(front):9.4f}"
            + "".join(f" {np.mean(scores[k]):8.4f} ± {np.std(scores[k]):.4f}" for k in names)
            + f" {ratio:10.1%}"
            + "".join(f" {seconds[k]:10.1f}" for k in names)
        )


if __name__ == "__main__":
    main()
