"""Hypervolume of hexjax's MOPSO against pymoo's NSGA-II at equal evaluations.

Both optimisers see the same JAX problem (pymoo through a jitted, vmapped wrapper); pymoo
only supplies NSGA-II, the reference fronts and the hypervolume indicator (reference point
1.1 in every objective). MOPSO's seconds include its one compilation per problem.

    python benchmarks/bench_mopso_peers.py [--particles 100] [--iterations 200] [--seeds 5]
"""

import argparse
import time

import jax
import jax.numpy as jnp
import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.problem import Problem as PymooProblem
from pymoo.indicators.hv import HV
from pymoo.optimize import minimize
from pymoo.problems import get_problem
from pymoo.util.ref_dirs import get_reference_directions

jax.config.update("jax_enable_x64", True)

from hexjax import benchmark_problems as problems  # noqa: E402  (after x64 is on)
from hexjax import mopso  # noqa: E402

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
        self._objectives = jax.jit(jax.vmap(lambda x: problem.evaluate(x)[0]))

    def _evaluate(self, x, out, *args, **kwargs):
        out["F"] = np.asarray(self._objectives(jnp.asarray(x)))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--particles", type=int, default=100)
    parser.add_argument("--repository", type=int, default=100)
    parser.add_argument("--iterations", type=int, default=200)
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args()

    print(
        f"MOPSO {args.particles} particles x {args.iterations} iterations, repository "
        f"{args.repository}; NSGA-II population {args.particles}, same evaluations"
    )
    print(
        f"{'problem':8} {'evals':>7} {'front HV':>9} {'MOPSO HV':>17} {'NSGA-II HV':>17}"
        f" {'MOPSO s':>8} {'NSGA-II s':>9}"
    )
    for name, problem in PROBLEMS.items():
        front = reference_front(name)
        indicator = HV(ref_point=np.full(front.shape[1], 1.1))
        pymoo_problem = JaxProblem(problem, front.shape[1])
        scores = {"mopso": [], "nsga2": []}
        seconds = {"mopso": 0.0, "nsga2": 0.0}
        for seed in range(args.seeds):
            start = time.perf_counter()
            result = mopso.run(
                problem, jax.random.key(seed), args.particles, args.repository, args.iterations
            )
            seconds["mopso"] += time.perf_counter() - start
            scores["mopso"].append(indicator(result.F))

            start = time.perf_counter()
            nsga2 = minimize(
                pymoo_problem,
                NSGA2(pop_size=args.particles),
                ("n_eval", result.evaluations),
                seed=seed,
            )
            seconds["nsga2"] += time.perf_counter() - start
            scores["nsga2"].append(indicator(nsga2.F))
        mopso_hv, nsga2_hv = (f"{np.mean(s):.4f} ± {np.std(s):.4f}" for s in scores.values())
        print(
            f"{name:8} {result.evaluations:7d} {indicator(front):9.4f} {mopso_hv:>17} "
            f"{nsga2_hv:>17} {seconds['mopso']:8.1f} {seconds['nsga2']:9.1f}"
        )


if __name__ == "__main__":
    main()
