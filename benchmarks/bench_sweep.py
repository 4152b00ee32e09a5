"""A planning sweep against the shell loop it replaces, and the wall time of a gain grid.

    python benchmarks/bench_sweep.py plan --particles 40 --iterations 30
    python benchmarks/bench_sweep.py gains --size 32

``plan``: a 4 × 4 grid of targets (x, y in ±100 mm) as one `hexjax sweep plan`, against 16
`hexjax plan` runs of the same targets and budget, one after another, as a shell loop would
run them. A first, untimed sweep fills the compilation cache (the MOPSO program and the 1 kHz
re-checks of the same picks), so both sides run warm; every command is a fresh process, as
from a shell, and the two sides run in the same session (interleaved figures only: other
work on the machine moves both), and the sweep's ``summary.json`` says where its own time
went (search, check, polish, pick, files). ``gains``: one `hexjax sweep gains` over a
size × size grid of α1 × α2 on the thesis's 10 s path, wall time of the call (compilation
included).
"""

import argparse
import itertools
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
AXIS_MM = np.linspace(-100.0, 100.0, 4).tolist()  # as `--grid x_mm=-100:100:4` spaces them


def timed(command: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "hexjax", *command], cwd=ROOT, check=False, capture_output=True
    )
    return time.perf_counter() - start


def bench_plan(args, scratch: Path) -> None:
    budget = ["--particles", str(args.particles), "--iterations", str(args.iterations)]
    grid = ["--grid", "x_mm=-100:100:4", "--grid", "y_mm=-100:100:4"]
    warm = timed(["sweep", "plan", *grid, *budget, "--out", str(scratch / "warm")])
    sweep = timed(["sweep", "plan", *grid, *budget, "--out", str(scratch / "sweep")])
    lone = 0.0
    for i, (x, y) in enumerate(itertools.product(AXIS_MM, AXIS_MM)):
        target = f"--target={x!r},{y!r},0,0,0,0"
        lone += timed(["plan", target, *budget, "--out", str(scratch / f"plan-{i}")])
    print(f"sweep plan, 16 targets at {args.particles} x {args.iterations}:")
    print(f"  first sweep (filling the cache) {warm:.1f} s")
    print(f"  sweep {sweep:.1f} s; 16 lone plans {lone:.1f} s; ratio {sweep / lone:.2f}")
    seconds = json.loads((scratch / "sweep" / "summary.json").read_text()).get("seconds", {})
    print("  the sweep's own seconds: " + ", ".join(f"{k} {v:.1f}" for k, v in seconds.items()))


def bench_gains(args, scratch: Path) -> None:
    n = args.size
    params = ["--param", f"kp_rate=0.01:1:{n}:log", "--param", f"kd_rate=0.001:0.1:{n}:log"]
    wall = timed(["sweep", "gains", *params, "--force", "--out", "runs/bench-sweep-gains"])
    print(f"sweep gains, {n} x {n} grid, 10 s closed loops, one call: {wall:.1f} s")
    print("  figures in runs/bench-sweep-gains")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=["plan", "gains"])
    parser.add_argument("--particles", type=int, default=40)
    parser.add_argument("--iterations", type=int, default=30)
    parser.add_argument("--size", type=int, default=32)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        {"plan": bench_plan, "gains": bench_gains}[args.what](args, Path(scratch))


if __name__ == "__main__":
    main()
