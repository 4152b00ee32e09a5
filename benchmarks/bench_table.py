"""One table of every `hexjax bench` run under a folder, against the measured peaks.

    python benchmarks/bench_table.py RUNS_DIR [--json FILE]

Reads RUNS_DIR/*/summary.json (as `benchmarks/gpu_session.sh` leaves them) and prints, per
measured program, compile and median run seconds, the rate, the achieved FLOP/s and bytes/s,
and their fractions of the device's measured float64 FMA-chain rate and copy bandwidth (from
the run of `hexjax bench peaks` among them, if any). ``--json`` writes every summary into
one file, keyed by its run folder's name.
"""

import argparse
import json
from pathlib import Path

from rich.console import Console
from rich.table import Table

from hexjax.runtime.measure import format_si


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    summaries = {
        path.parent.name: json.loads(path.read_text())
        for path in sorted(args.runs.glob("*/summary.json"))
    }
    if args.json is not None:
        args.json.write_text(json.dumps(summaries, indent=1) + "\n")
    peaks = next((s["peaks"] for s in summaries.values() if "peaks" in s), None)
    vector = peaks["fma_chain_float64"]["flop_per_s"] if peaks else None
    copy = peaks["copy"]["bytes_per_s"] if peaks else None
    # A command's own summary.json (a `job` of gpu_session.sh) names no device: not a bench run.
    device = next((s["device"] for s in summaries.values() if "device" in s), "no bench runs")
    table = Table(title=f"hexjax bench: {device}")
    for column in ["run", "program", "compile s", "run s", "rate", "FLOP/s", "of f64 FMA", "B/s"]:
        table.add_column(column, justify="left" if column in ("run", "program") else "right")
    table.add_column("of copy", justify="right")
    for run, summary in summaries.items():
        for name, p in summary.get("programs", {}).items():
            achieved = p.get("achieved") or {}
            flops, moved = achieved.get("flop_per_s"), achieved.get("bytes_per_s")
            table.add_row(
                run,
                name,
                f"{p['compile_s']:.1f}",
                f"{p['run_s_median']:.4g}",
                format_si(p.get("per_s"), f"{p.get('unit', '')}/s") if "per_s" in p else "–",
                format_si(flops, "F/s"),
                f"{flops / vector:.1%}" if flops and vector else "–",
                format_si(moved, "B/s"),
                f"{moved / copy:.1%}" if moved and copy else "–",
            )
    console = Console(width=200)
    console.print(table)
    if peaks:
        matmul, chain32 = (peaks[k]["flop_per_s"] for k in ("matmul_float64", "fma_chain_float32"))
        console.print(
            f"peaks: copy {format_si(copy, 'B/s')}, "
            f"float64 FMA chain {format_si(vector, 'FLOP/s')}, "
            f"float64 matrix product {format_si(matmul, 'FLOP/s')}, "
            f"float32 FMA chain {format_si(chain32, 'FLOP/s')}"
        )
    for run, summary in summaries.items():
        if "relative_difference" in summary:
            for part, values in summary["relative_difference"].items():
                cells = ", ".join(f"{k} {v:.1e}" for k, v in values.items())
                console.print(f"{run}: float32 vs float64, {part}: {cells}")


if __name__ == "__main__":
    main()
