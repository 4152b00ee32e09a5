"""The planner's per-candidate evaluation, this checkout against another one, interleaved.

    python benchmarks/bench_evaluation.py --baseline PATH [--candidates 32] [--samples 1000]
        [--rounds 3]

PATH is another checkout of hexjax (``git worktree add /tmp/base REV``). Both versions'
`hexjax.planning.candidate.evaluate` (objectives and constraint violation of one candidate) run on
the same random candidates of the thesis case, each as one jitted `lax.map`, in alternating rounds
in one process, so that a machine whose speed drifts affects both alike. Prints the compile
time, the milliseconds per candidate of every round, and how far the two results differ.
"""

import argparse
import contextlib
import sys
import time

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

from hexjax.config import load_config  # noqa: E402
from hexjax.jobs import plan_problem  # noqa: E402
from hexjax.planning import candidate  # noqa: E402  (after x64 is on)


@contextlib.contextmanager
def _package_from(path: str):
    """Import `hexjax` from the checkout at path inside the block; this one's is restored after.

    The modules imported inside keep their own references, so the baseline's functions keep
    working after the block."""
    ours = {k: sys.modules.pop(k) for k in list(sys.modules) if k.split(".")[0] == "hexjax"}
    sys.path.insert(0, path)
    try:
        yield
    finally:
        sys.path.remove(path)
        for k in [k for k in sys.modules if k.split(".")[0] == "hexjax"]:
            del sys.modules[k]
        sys.modules.update(ours)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", required=True, help="path of another hexjax checkout")
    parser.add_argument("--config", default="configs/thesis.yaml")
    parser.add_argument("--candidates", type=int, default=32)
    parser.add_argument("--samples", type=int, default=1000)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()

    planning = plan_problem.planning_problem(load_config(args.config))
    with _package_from(args.baseline):
        import hexjax.planning.candidate as baseline

    key = jax.random.PRNGKey(0)
    problem = planning.problem
    shape = (args.candidates, problem.lower.size)
    candidates = jax.random.uniform(key, shape, minval=problem.lower, maxval=problem.upper)
    versions = {"baseline": baseline, "this checkout": candidate}
    runs, results = {}, {}
    for name, module in versions.items():

        def evaluate_all(x, module=module):
            def one(decision):
                return module.evaluate(
                    planning.model,
                    planning.limits,
                    planning.start,
                    planning.end,
                    args.samples,
                    decision,
                )

            return jax.lax.map(one, x)

        runs[name] = jax.jit(evaluate_all)
        t0 = time.perf_counter()
        results[name] = jax.block_until_ready(runs[name](candidates))
        print(f"{name}: compile and first run {time.perf_counter() - t0:.1f} s")
    (f_base, cv_base), (f_new, cv_new) = (results[name] for name in versions)
    relative = np.max(np.abs(np.asarray(f_new) - f_base) / np.abs(np.asarray(f_base)))
    print(
        f"objectives differ by {relative:.1e} relative, "
        f"violations by {np.max(np.abs(np.asarray(cv_new) - cv_base)):.1e}"
    )
    per_candidate = {name: [] for name in versions}
    for _ in range(args.rounds):
        for name, run in runs.items():
            t0 = time.perf_counter()
            jax.block_until_ready(run(candidates))
            per_candidate[name].append((time.perf_counter() - t0) / args.candidates * 1e3)
    for name, times in per_candidate.items():
        print(f"{name}: ms a candidate by round {np.round(times, 2).tolist()}")
    ratio = np.array(per_candidate["baseline"]) / np.array(per_candidate["this checkout"])
    print(f"speed-up by round {np.round(ratio, 2).tolist()}")


if __name__ == "__main__":
    main()
