"""What a device spent its time on, from a `hexjax bench --profile` trace.

    python benchmarks/trace_kernels.py PROFILE_DIR [--steps N] [--top K]

Reads the trace JAX's profiler writes (``*.trace.json.gz`` or ``perfetto_trace.json.gz``
under PROFILE_DIR) and prints, per device timeline (a GPU stream, XLA's op and module lines):
its events, their busy time (nested events counted once), the span from its first event's
start to its last event's end, and the busy share of that span (the rest is the device
waiting: launches, host round trips, dependencies); then its K costliest event names with
count, total and mean time. With ``--steps`` (the dependent steps of a scanned program, e.g.
10 000 for 10 s at 1 kHz) it also gives events and busy microseconds a step. Host timelines
are left out.
"""

import argparse
import gzip
import json
from collections import defaultdict
from pathlib import Path

from rich.console import Console
from rich.table import Table


def load_events(profile_dir: Path) -> list[dict]:
    """The trace's complete events (``ph == "X"``), each with ``line`` = "process / thread"."""
    paths = sorted(profile_dir.rglob("perfetto_trace.json.gz")) or sorted(
        profile_dir.rglob("*.trace.json.gz")
    )
    if not paths:
        raise SystemExit(f"{profile_dir}: no *.trace.json.gz or perfetto_trace.json.gz")
    with gzip.open(paths[-1], "rt") as file:
        trace = json.load(file)
    events = trace["traceEvents"] if isinstance(trace, dict) else trace
    processes, threads = {}, {}
    for event in events:
        if event.get("ph") == "M" and event.get("name") == "process_name":
            processes[event["pid"]] = event["args"]["name"]
        elif event.get("ph") == "M" and event.get("name") == "thread_name":
            threads[event["pid"], event["tid"]] = event["args"]["name"]
    complete = []
    for event in events:
        if event.get("ph") != "X" or "dur" not in event:
            continue
        process = processes.get(event["pid"], str(event["pid"]))
        if "host" in process.lower():
            continue
        thread = threads.get((event["pid"], event.get("tid")), str(event.get("tid")))
        complete.append(event | {"line": f"{process} / {thread}"})
    return complete


def busy_us(events: list[dict]) -> float:
    """Microseconds covered by at least one of ``events`` (nested events count once)."""
    busy, end = 0.0, float("-inf")
    for event in sorted(events, key=lambda e: e["ts"]):
        start, stop = max(event["ts"], end), event["ts"] + event["dur"]
        if stop > start:
            busy, end = busy + stop - start, stop
    return busy


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("profile", type=Path)
    parser.add_argument("--steps", type=int, default=None)
    parser.add_argument("--top", type=int, default=12)
    args = parser.parse_args()
    by_line = defaultdict(list)
    for event in load_events(args.profile):
        by_line[event["line"]].append(event)
    console = Console(width=160)
    if not by_line:
        console.print(f"{args.profile}: no device events in the trace")
        return
    per_step = args.steps or 1
    lines = Table(title=f"device timelines in {args.profile}")
    for column in ["timeline", "events", "busy ms", "span ms", "busy share"]:
        lines.add_column(column, justify="left" if column == "timeline" else "right")
    if args.steps:
        lines.add_column("events a step", justify="right")
        lines.add_column("busy µs a step", justify="right")
    ranked = sorted(by_line.items(), key=lambda item: -sum(e["dur"] for e in item[1]))
    for line, events in ranked:
        busy = busy_us(events)
        span = max(e["ts"] + e["dur"] for e in events) - min(e["ts"] for e in events)
        row = [line, str(len(events)), f"{busy / 1e3:.2f}", f"{span / 1e3:.2f}"]
        row.append(f"{busy / span:.1%}" if span > 0 else "—")
        if args.steps:
            row += [f"{len(events) / per_step:.1f}", f"{busy / per_step:.1f}"]
        lines.add_row(*row)
    console.print(lines)
    for line, events in ranked[:3]:
        names = defaultdict(list)
        for event in events:
            names[event["name"]].append(event["dur"])
        busy = busy_us(events)
        table = Table(title=f"costliest in {line}")
        for column in ["name", "count", "total ms", "mean µs", "of busy"]:
            table.add_column(column, justify="left" if column == "name" else "right")
        for name, durations in sorted(names.items(), key=lambda item: -sum(item[1]))[: args.top]:
            total = sum(durations)
            table.add_row(
                name[:90],
                str(len(durations)),
                f"{total / 1e3:.2f}",
                f"{total / len(durations):.2f}",
                f"{total / busy:.1%}",
            )
        console.print(table)


if __name__ == "__main__":
    main()
