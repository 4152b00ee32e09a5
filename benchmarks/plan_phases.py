"""Where the seconds of one `hexjax plan` process go, by the stages of the pipeline.

Wraps the functions that a plan's stages are (the imports, the backend's start, the problem's
build, the search, the full-fidelity check, the polish, the pick, the program loads, each
output file and figure) with timers, runs the command line as a user does, and prints each
stage's calls and inclusive seconds, with the process's own total. cProfile cannot say this:
the program cache's loads and the figures happen across threads it does not follow.

    python benchmarks/plan_phases.py [ARGS...]        # ARGS as `hexjax plan`'s

Writes nothing but the plan's run folder (``--out``, default /tmp/plan-phases).
"""

import functools
import importlib
import sys
import time

STARTED = time.perf_counter()
import jax  # noqa: E402  (timed: the first stage)

IMPORTED_JAX = time.perf_counter()

# (module, attribute) of each stage, looked up where the caller finds it. Inclusive times: a
# stage inside another counts in both (the program loads inside the search, say).
STAGES = (
    ("hexjax.runtime.platforms", "start"),
    ("hexjax.jobs.plan_problem", "planning_problem"),
    ("hexjax.jobs.plan", "plan"),
    ("hexjax.planning.planner", "search"),
    ("hexjax.planning.planner", "conclude"),
    ("hexjax.planning.planner", "exact_fronts"),
    ("hexjax.planning.planner", "choose"),
    ("hexjax.planning.planner", "polish_fronts"),
    ("hexjax.planning.planner", "choose_polished"),
    ("hexjax.runtime.program_cache", "ProgramCache._load"),
    ("hexjax.runtime.program_cache", "ProgramCache._compile"),
    ("hexjax.jobs.plan_outputs", "write_run"),
    ("hexjax.viz.plots", "pareto_front"),
    ("hexjax.viz.plots", "task_space_path"),
    ("hexjax.viz.plots", "joint_space_motion"),
    ("hexjax.jobs.report_page", "write"),
)
spent: dict[str, list[float]] = {}


def _timed(label: str, fn):
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        start = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            spent.setdefault(label, []).append(time.perf_counter() - start)

    return wrapper


def _wrap_stages() -> None:
    for module_name, path in STAGES:
        owner = importlib.import_module(module_name)
        *outer, name = path.split(".")
        for part in outer:
            owner = getattr(owner, part)
        label = f"{module_name.removeprefix('hexjax.')}.{path}"
        setattr(owner, name, _timed(label, getattr(owner, name)))


def main(argv: list[str]) -> int:
    before = time.perf_counter()
    import hexjax.cli
    import hexjax.cli.plan  # noqa: F401  (the verb's module, imported by the command line)

    imported = time.perf_counter()
    _wrap_stages()  # imports the job modules that the verb would import later
    wrapped = time.perf_counter()
    args = argv or ["--out", "/tmp/plan-phases", "--force"]
    status = hexjax.cli.main(["plan", *args])
    finished = time.perf_counter()
    rows = [
        ("import jax", 1, IMPORTED_JAX - STARTED),
        ("import hexjax.cli (and the plan verb)", 1, imported - before),
        ("import the jobs", 1, wrapped - imported),
        *((label, len(times), sum(times)) for label, times in spent.items()),
        ("the command line, in all", 1, finished - wrapped),
        ("this script, in all", 1, finished - STARTED),
    ]
    print(f"{'stage':<48} {'calls':>5} {'seconds':>8}   ({jax.devices()[0].device_kind})")
    for label, calls, seconds in rows:
        print(f"{label:<48} {calls:>5} {seconds:>8.3f}")
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
