"""What sets the fastest motion of each problem of a `hexjax sweep plan` run: the box or a limit.

    python benchmarks/fastest_margins.py RUN_DIR

For each problem of the run (``fronts.npz``, its ``config.yaml`` and ``sweep.json``: a grid
or a CSV of targets), its fastest feasible front member (`hexjax.planning.bounds`) re-checked
every ``planner.check_step`` (`hexjax.planning.pick.recheck`): its time, its knot intervals
at ``planner.interval_s``'s lower bound, and its least margin of the servo's speed,
acceleration and torque limits and of every constraint. A least margin near 0 says a limit
sets the time; six intervals on the bound, that the box does.
"""

import argparse
import json
from pathlib import Path

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

from hexjax.config import convert, load_config  # noqa: E402  (after x64 is on)
from hexjax.jobs import plan_problem  # noqa: E402
from hexjax.planning import trajectory  # noqa: E402
from hexjax.planning.bounds import bound_contacts, fastest_feasible  # noqa: E402
from hexjax.planning.pick import recheck  # noqa: E402
from hexjax.planning.settings import check_capacity  # noqa: E402


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "run", type=Path, help="a hexjax sweep plan run directory (--grid, --targets)"
    )
    run = parser.parse_args().run
    config = load_config(run / "config.yaml")
    settings = convert.planner_settings(config.planner)
    lower, upper = trajectory.decision_bounds(settings.increment, settings.interval)
    spec = json.loads((run / "sweep.json").read_text())
    if spec["kind"] == "vary":
        parser.error(f"{run}: a --vary sweep, whose problems are other models; give a target's")
    with np.load(run / "fronts.npz") as fronts:
        F, X, CV, inputs = fronts["F"], fronts["X"], fronts["CV"], fronts["inputs"]
    at_lower = bound_contacts(X, lower, upper).intervals_at_lower
    print(f"planner.interval_s {list(settings.interval)} s")
    for problem, best in enumerate(fastest_feasible(F, CV)):
        target = ", ".join(
            f"{n} {v:g}" for n, v in zip(spec["names"], inputs[problem], strict=True) if v
        )
        if best < 0:
            print(f"{target or 'home'}: no feasible member")
            continue
        planning = plan_problem.planning_problem(
            plan_problem.with_overrides(config, target_mm_deg=list(inputs[problem]))
        )
        step, capacity = settings.check_step, check_capacity(settings)
        _, objectives, margins = recheck(planning, X[problem, best], step, capacity)
        least = {name: float(np.min(m)) for name, m in margins._asdict().items()}
        binding = min(least, key=least.get)
        print(
            f"{target or 'home'}: {objectives[0]:.4f} s, {at_lower[problem, best]} of "
            f"{trajectory.N_INTERVALS} intervals on the bound; least margin: speed "
            f"{least['speed']:+.3f}, acceleration {least['acceleration']:+.3f}, torque "
            f"{least['torque']:+.3f}, of all {binding} {least[binding]:+.3f}"
        )


if __name__ == "__main__":
    main()
