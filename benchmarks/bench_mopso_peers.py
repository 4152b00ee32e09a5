"""Hypervolume of hexjax's MOPSO against pymoo's NSGA-II and MOPSO-CD at equal evaluations.

All three optimisers see the same JAX problem (pymoo and MOPSO-CD through one jitted, vmapped
evaluation); pymoo supplies NSGA-II, the reference fronts and the hypervolume indicator
(reference point 1.1 in every objective); MOPSO-CD (Raquel & Naval 2005) is
`benchmarks/mopso_cd.py`, as pymoo has none. MOPSO's seconds include its one compilation per
problem.

    python benchmarks/bench_mopso_peers.py [--particles 100] [--iterations 200] [--seeds 5]
        [--archive grid|crowding]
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

import mopso_cd  # noqa: E402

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
        self.batch = numpy_batch(problem)

    def _evaluate(self, x, out, *args, **kwargs):
        out["F"] = self.batch(x)[0]


def numpy_batch(problem: mopso.Problem):
    """`X (n, d) -> (F (n, m), CV (n,))` as NumPy arrays, one jitted, vmapped call."""
    evaluate = jax.jit(jax.vmap(problem.evaluate))
    return lambda x: tuple(np.asarray(a) for a in evaluate(jnp.asarray(x)))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--particles", type=int, default=100)
    parser.add_argument("--repository", type=int, default=100)
    parser.add_argument("--iterations", type=int, default=200)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--archive", choices=mopso.ARCHIVES, default="grid", help="MOPSO archive")
    args = parser.parse_args()

    print(
        f"MOPSO ({args.archive} archive) and MOPSO-CD {args.particles} particles x "
        f"{args.iterations} iterations, "
        f"repository {args.repository}; NSGA-II population {args.particles}, same evaluations"
    )
    print(
        f"{'problem':8} {'evals':>7} {'front HV':>9} {'MOPSO HV':>17} {'NSGA-II HV':>17}"
        f" {'MOPSO-CD HV':>17} {'MOPSO/best':>10} {'MOPSO s':>8} {'NSGA-II s':>9} {'CD s':>6}"
    )
    for name, problem in PROBLEMS.items():
        front = reference_front(name)
        indicator = HV(ref_point=np.full(front.shape[1], 1.1))
        pymoo_problem = JaxProblem(problem, front.shape[1])
        scores = {"mopso": [], "nsga2": [], "mopso_cd": []}
        seconds = {"mopso": 0.0, "nsga2": 0.0, "mopso_cd": 0.0}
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

            start = time.perf_counter()
            _, cd_front, _, _ = mopso_cd.run(
                pymoo_problem.batch,
                np.asarray(problem.lower),
                np.asarray(problem.upper),
                args.particles,
                args.repository,
                args.iterations,
                seed,
            )
            seconds["mopso_cd"] += time.perf_counter() - start
            scores["mopso_cd"].append(indicator(cd_front))
        means = {k: np.mean(s) for k, s in scores.items()}
        ratio = means["mopso"] / max(means["nsga2"], means["mopso_cd"])
        hv = {k: f"{np.mean(s):.4f} ± {np.std(s):.4f}" for k, s in scores.items()}
        print(
            f"{name:8} {result.evaluations:7d} {indicator(front):9.4f} {hv['mopso']:>17} "
            f"{hv['nsga2']:>17} {hv['mopso_cd']:>17} {ratio:10.1%} {seconds['mopso']:8.1f} "
            f"{seconds['nsga2']:9.1f} {seconds['mopso_cd']:6.1f}"
        )


if __name__ == "__main__":
    main()
