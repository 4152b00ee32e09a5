"""`hexjax bench NAME`: one program measured on this device, a subcommand a benchmark
(`hexjax.jobs.bench`): compile and run time, XLA's cost, the device's peaks."""

import argparse
from pathlib import Path

import jax
from rich.table import Table

from hexjax.cli.common import console, run_directory
from hexjax.cli.options import add_parser, config_file, count, run_options
from hexjax.config import load_config
from hexjax.files.json_file import write_json
from hexjax.files.runs import default_run_dir
from hexjax.runtime.measure import format_si


def add_parsers(sub) -> None:
    """`hexjax bench NAME`: one subcommand a benchmark, the run options shared."""
    help = "Measure a program on this device: compile and run time, XLA's cost, peaks."
    be = sub.add_parser("bench", help=help, description=help)
    names = be.add_subparsers(dest="benchmark", required=True, metavar="BENCHMARK")
    shared = argparse.ArgumentParser(add_help=False)
    run_options(shared, "runs/bench-<name>-<time>")
    shared.add_argument(
        "--dtype", choices=["float64", "float32"], default="float64", help="default %(default)s"
    )
    shared.add_argument(
        "--repeats",
        type=count,
        default=3,
        help="timed runs after the warm-up (default %(default)s)",
    )
    shared.add_argument(
        "--profile", action="store_true", help="also write a profile of one run to OUT/profile"
    )

    def benchmark(name, help):
        return add_parser(names, name, run, help, parents=[shared])

    ki = benchmark("kinematics", "Batched IK, margins and Jacobians, and Newton FK.")
    ki.add_argument(
        "--poses", type=count, default=100_000, help="poses in the batch (default %(default)s)"
    )
    ki.add_argument(
        "--fk", action=argparse.BooleanOptionalAction, default=True, help="also FK (default on)"
    )
    pl = benchmark("plan", "The MOPSO planner and one batch of its evaluation.")
    pl.add_argument("--particles", type=count, default=200, help="swarm (default %(default)s)")
    pl.add_argument("--iterations", type=count, default=200, help="default %(default)s")
    pl.add_argument(
        "--samples", type=count, default=1000, help="samples a trajectory (default %(default)s)"
    )
    sim = benchmark("simulate", "A vmapped batch of ASMC closed loops (the config's path).")
    sim.add_argument(
        "--batch", type=count, default=None, help="rollouts (default 4096 on a GPU, 16 on a CPU)"
    )
    sim.add_argument("--plant", choices=["analytic", "mjx"], default="analytic")
    sim.add_argument(
        "--loop",
        choices=["kernel", "lanes", "vmap"],
        default="lanes",
        help="the batch as the trailing axis on the closed-form plant, the whole scan as one "
        "Pallas kernel (kernel) or as XLA ops (lanes, the default of the analytic plant); or a "
        "vmapped run on the autodiff plant (vmap, their reference; the MJX plant's only)",
    )
    benchmark(
        "tune", "One tuning step of the config's training batch: loss, gradient."
    ).add_argument(
        "--gradient",
        choices=["forward", "reverse"],
        default=None,
        help="forward or checkpointed reverse mode (default: the config's tune.gradient)",
    )
    sw = benchmark("sweep", "Planning problems on a grid of targets as one batched program.")
    sw.add_argument("--problems", type=count, default=64, help="default %(default)s")
    sw.add_argument("--particles", type=count, default=200, help="swarm (default %(default)s)")
    sw.add_argument("--iterations", type=count, default=200, help="default %(default)s")
    for p in (pl, sw):
        p.add_argument(
            "--evaluation-batch",
            type=count,
            default=None,
            help="candidates evaluated together (default: the config's planner.evaluation_batch)",
        )
    pk = benchmark("peaks", "The device's copy bandwidth, matrix and FMA-chain FLOP/s.")
    pk.add_argument("--copy-mib", type=count, default=None, help="default 1024 GPU, 128 CPU")
    pk.add_argument("--matmul-n", type=count, default=None, help="default 8192 GPU, 1024 CPU")
    pk.add_argument("--fma-n", type=count, default=None, help="default 2^26 GPU, 2^22 CPU")
    pk.add_argument("--fma-depth", type=count, default=256, help="default %(default)s")
    pr = benchmark(
        "precision",
        "Objectives and tracking errors in --dtype, against another run's (float32 vs float64).",
    )
    pr.add_argument(
        "--candidates", type=count, default=64, help="random candidates (default %(default)s)"
    )
    pr.add_argument(
        "--reference",
        type=Path,
        default=None,
        metavar="DIR",
        help="a `hexjax bench precision` run (e.g. float64) to compare with",
    )


def _table(summary: dict) -> Table:
    """One row per measured program: compile and run seconds, rate, cost, achieved rates."""
    table = Table(
        title=f"hexjax bench {summary['benchmark']}: {summary['device']}, {summary['dtype']}, "
        f"jax {summary['jax_version']}"
    )
    columns = [
        "program", "compile s", "run s", "rate", "FLOP/unit", "B/unit", "kernels", "FLOP/s", "B/s"
    ]  # fmt: skip
    for column in columns:
        table.add_column(column, justify="left" if column == "program" else "right")
    for name, p in summary.get("programs", {}).items():
        unit = p.get("unit")
        per = p.get("cost_per_unit") or {}
        achieved = p.get("achieved") or {}
        table.add_row(
            name,
            f"{p['compile_s']:.2f}",
            f"{p['run_s_median']:.4g}",
            format_si(p.get("per_s"), f"{unit}/s") if unit else "–",
            format_si(per.get("flops"), "F") if per else "–",
            format_si(per.get("bytes_accessed"), "B") if per else "–",
            _kernels(p.get("kernels")),
            format_si(achieved.get("flop_per_s"), "F/s") if achieved else "–",
            format_si(achieved.get("bytes_per_s"), "B/s") if achieved else "–",
        )
    return table


def _kernels(kernels: dict | None) -> str:
    """The kernels column: a trip of the main loop's ("/trip"), else the program's."""
    if not kernels:
        return "–"
    trip = kernels["a_loop_trip"]
    return f"{trip}/trip" if trip is not None else str(kernels["in_all"])


def _notes(summary: dict) -> list[str]:
    """The lines printed under the table: peaks, or float32's agreement with float64."""
    if "peaks" in summary:
        peaks = summary["peaks"]
        lines = [f"copy: {format_si(peaks['copy']['bytes_per_s'], 'B/s')} (read + written)"]
        for dtype in ("float64", "float32"):
            matmul, chain = (
                peaks[f"{kind}_{dtype}"]["flop_per_s"] for kind in ("matmul", "fma_chain")
            )
            lines.append(
                f"{dtype}: matrix product {format_si(matmul, 'FLOP/s')}, "
                f"FMA chain {format_si(chain, 'FLOP/s')}"
            )
        return lines
    if "relative_difference" in summary:
        lines = []
        for part, values in summary["relative_difference"].items():
            cells = ", ".join(f"{name} {value:.1e}" for name, value in values.items())
            lines.append(f"float32 vs float64, {part}: {cells}")
        tolerance, within = summary["tolerance"], summary["within_tolerance"]
        beyond = [name for name, ok in within.items() if not ok]
        agree = "all" if not beyond else "all but " + ", ".join(beyond)
        lines.append(f"within {tolerance:g} relative: {agree}")
        return lines
    if "batch_over_one" in summary:
        problems = summary["sizes"]["problems"]
        return [
            f"{problems} problems in {summary['batch_over_one']:.2f}x the time of one: "
            f"{summary['speedup_over_sequential']:.1f}x faster than {problems} runs in turn"
        ]
    return []


def _planner(args) -> dict:
    """The planner's options of `bench plan` and `bench sweep`."""
    return dict(evaluation_batch=args.evaluation_batch, seed=args.seed)


def run(args) -> int:
    from hexjax.runtime import xla_cpu

    # Before the first computation (importing MJX makes one): the CPU runtime as the
    # measured command sets it.
    if args.benchmark in ("plan", "sweep"):
        xla_cpu.one_device_per_core()
        xla_cpu.older_fusion_emitters()
    elif args.benchmark in ("simulate", "tune", "precision"):
        xla_cpu.prefer_sequential_kernels()
    from hexjax.jobs import bench, bench_precision

    jax.config.update("jax_enable_x64", args.dtype == "float64")
    gpu = jax.default_backend() != "cpu"
    config = load_config(config_file(args))
    out = args.out if args.out is not None else default_run_dir(f"bench-{args.benchmark}")
    with run_directory(args, out, config, seed=args.seed) as out:
        profile = out / "profile" if args.profile else None
        common = dict(repeats=args.repeats, profile_dir=profile)
        if args.benchmark == "kinematics":
            summary = bench.kinematics_bench(
                config, args.poses, fk=args.fk, seed=args.seed, **common
            )
        elif args.benchmark == "plan":
            summary = bench.plan(
                config, args.particles, args.iterations, args.samples, **_planner(args), **common
            )
        elif args.benchmark == "simulate":
            batch = args.batch or (4096 if gpu else 16)
            summary = bench.simulate(config, batch, args.plant, args.loop, **common)
        elif args.benchmark == "tune":
            summary = bench.tune(config, gradient=args.gradient, **common)
        elif args.benchmark == "peaks":
            summary = bench.peaks(
                args.copy_mib * 2**20 if args.copy_mib else (2**30 if gpu else 2**27),
                args.matmul_n or (8192 if gpu else 1024),
                args.fma_n or (2**26 if gpu else 2**22),
                args.fma_depth,
            )
        elif args.benchmark == "precision":
            summary = bench_precision.precision(
                config,
                args.candidates,
                out,
                reference=args.reference,
                seed=args.seed,
                repeats=args.repeats,
            )
        else:
            summary = bench.sweep(
                config, args.problems, args.particles, args.iterations, **_planner(args), **common
            )
        write_json(out / "summary.json", summary)
    if summary.get("programs"):
        console.print(_table(summary))
    for line in _notes(summary):
        console.print(line)
    console.print(f"wrote {out / 'summary.json'}")
    return 0
