"""`hexjax plan` as a user times it: whole processes, this checkout against another, interleaved.

    python benchmarks/bench_plan_process.py --baseline PATH [--rounds 2] [-- PLAN ARGS...]

PATH is another checkout of hexjax (``git worktree add /tmp/base REV``). Each round runs, for
each version in turn, one cold process (a new, empty compilation cache: `JAX_COMPILATION_CACHE_DIR`
set to a fresh folder) and then one warm process on that cache, each ``python -m hexjax plan``
from the checkout's root with the same arguments (default: the thesis-size default config).
Prints each process's wall seconds and CPU seconds (user + system: on a shared machine the
wall time includes waiting for a core), and the pick's objectives of each run.
"""

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def timed_plan(checkout: Path, cache: Path, out: Path, plan_args: list[str]) -> dict:
    """Runs one `hexjax plan` process; its wall and CPU seconds and the pick's objectives."""
    env = dict(os.environ, JAX_COMPILATION_CACHE_DIR=str(cache))
    env.pop("PYTHONPATH", None)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    command = [sys.executable, "-m", "hexjax", "plan", "--out", str(out), "--force", *plan_args]
    done = subprocess.run(command, cwd=checkout, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode not in (0, 3):
        raise RuntimeError(f"{checkout}: exit {done.returncode}\n{done.stdout}\n{done.stderr}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    summary = json.loads((out / "summary.json").read_text())
    return {"wall": wall, "cpu": cpu, "pick": summary["pick"]["objectives"]}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", required=True, type=Path, help="another hexjax checkout")
    parser.add_argument("--rounds", type=int, default=1)
    parser.add_argument("plan_args", nargs="*", help="arguments of hexjax plan (after --)")
    args = parser.parse_args()
    versions = {"baseline": args.baseline.resolve(), "this checkout": ROOT}
    with tempfile.TemporaryDirectory() as tmp:
        for round_ in range(args.rounds):
            for name, checkout in versions.items():
                cache = Path(tmp) / f"cache-{round_}-{name.replace(' ', '-')}"
                for state in ("cold", "warm"):
                    out = Path(tmp) / f"run-{round_}-{name.replace(' ', '-')}-{state}"
                    result = timed_plan(checkout, cache, out, args.plan_args)
                    pick = ", ".join(f"{k} {v:.5g}" for k, v in result["pick"].items())
                    print(
                        f"round {round_} {name:13s} {state}: wall {result['wall']:6.1f} s, "
                        f"CPU {result['cpu']:6.1f} s; pick {pick}",
                        flush=True,
                    )


if __name__ == "__main__":
    main()
