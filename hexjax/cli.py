"""The `hexjax` command line: parse, run a job, write the run directory. Nothing else.

Exit statuses: 0 done; 2 bad input (one message naming the field, argument or file, no
traceback unless `--debug`); 3 finished, but the plan has no feasible pick or the simulation
diverged (its summary written); 130 interrupted by SIGINT, 143 by SIGTERM (the run directory
says `status: interrupted`, and the command that resumes it is printed).
"""

import argparse
import math
import sys
from pathlib import Path

import jax
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table

from hexjax.bench import format_si
from hexjax.compilation_cache import cache_compilations
from hexjax.config import load_config
from hexjax.errors import InputError
from hexjax.runs import (
    Terminated,
    default_run_dir,
    read_manifest,
    resume_command,
    run_directory,
    write_json,
)

DEFAULT_CONFIG = "configs/thesis.yaml"
EXIT_BAD_INPUT, EXIT_UNMET, EXIT_SIGINT = 2, 3, 130
console = Console()


def _run_directory(args, out, config, *, seed: int | None, resume: bool = False):
    """`runs.run_directory` for this command; its folder kept for the resume hint."""
    if out is not None and not str(out).strip():  # Path("") is ".": the working directory
        raise InputError(f"run folder {str(out)!r}: an empty path; name a folder for the run")
    args.out_dir = Path(out) if out is not None else default_run_dir(args.verb)
    return run_directory(
        args.verb,
        args.out_dir,
        config,
        seed=seed,
        argv=args.command,
        force=args.force,
        resume=resume,
    )


def progress_bar() -> Progress:
    """A rich progress bar with elapsed and remaining time."""
    return Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=console,
    )


def track(bar: Progress, description: str):
    """A `progress(done, total)` callback that drives a new task of the bar."""
    task = bar.add_task(description, total=None)
    return lambda done, total: bar.update(task, completed=done, total=total)


def cmd_workspace(args) -> int:
    from hexjax.jobs import workspace as job
    from hexjax.workspace import AXES, LIMIT_NAMES

    config = load_config(args.config)
    with _run_directory(args, args.out, config, seed=args.seed) as out:
        with progress_bar() as bar:
            report = job.run(config, out, args.seed, args.samples, lambda d: track(bar, d))
        if report.home_violations:
            console.print(
                f"[yellow]warning: the home pose itself violates "
                f"{', '.join(report.home_violations)}; every single-axis bound is 0[/yellow]"
            )
        table = Table(title="Single-axis workspace (others at home)")
        for column in ["axis", "lower", "upper", "limited by (lower / upper)", "thesis"]:
            table.add_column(column)
        for i, axis in enumerate(AXES):
            lo, hi = job.display(report.scan.bounds[i], i)
            t_lo, t_hi = job.display(report.thesis_box[i], i)
            names = [LIMIT_NAMES[k] if k >= 0 else "scan range" for k in report.scan.limited_by[i]]
            unit = "mm" if i < 3 else "deg"
            row = [f"{lo:.1f}", f"{hi:.1f}", " / ".join(names), f"{t_lo:.0f} … {t_hi:.0f}"]
            table.add_row(f"{axis} [{unit}]", *row)
        console.print(table)
        volume, in_box = report.volume, report.in_box
        console.print(
            f"6-D feasible volume ≈ {volume.volume:.4g} m³·rad³ "
            f"({volume.fraction:.2%} ± {volume.standard_error:.2%} of the "
            f"{job.ENCLOSING}× scan box); thesis box feasible: "
            f"{in_box.fraction:.2%} ± {in_box.standard_error:.2%}"
        )
    console.print(f"wrote {out}")
    return 0


def _pose_mm_deg(text: str) -> list[float]:
    """Six comma-separated numbers: x, y, z mm and roll, pitch, yaw deg."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 6 or not all(map(math.isfinite, values)):
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected six finite numbers x,y,z,roll,pitch,yaw (mm, deg)"
        )
    return values


def _count(text: str) -> int:
    """A whole number ≥ 1 (an argument's count)."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a whole number >= 1")
    return value


def _seed(text: str) -> int:
    """A whole number ≥ 0 (a PRNG seed)."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value < 2**63:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a whole number >= 0")
    return value


def _positive(text: str) -> float:
    """A finite number > 0 (a rate or a speed)."""
    try:
        value = float(text)
    except ValueError:
        value = 0.0
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text!r}: expected a number > 0")
    return value


def cmd_plan(args) -> int:
    from hexjax import xla_cpu
    from hexjax.jobs import plan

    xla_cpu.one_device_per_core()  # before the first computation: see hexjax.xla_cpu

    if args.resume is not None:
        out, manifest = args.resume, read_manifest(args.resume)
        if manifest is None or manifest.get("verb") != "plan":
            raise InputError(f"--resume {out}: no plan run to continue there")
        config, seed = load_config(f"{out}/config.yaml"), manifest["seed"]
    else:
        out, seed = args.out, args.seed
        config = plan.with_overrides(
            load_config(args.config),
            target_mm_deg=args.target,
            n_particles=args.particles,
            n_iterations=args.iterations,
            polish=False if args.no_polish else None,
        )
    plan.planning_problem(config)  # an unreachable target fails here, before the run
    spec = config.planner
    # A resumed run keeps its directory's config.yaml; a new one plans with the config.yaml
    # it writes, so that a resume from that file continues exactly the same problem.
    recorded = None if args.resume is not None else config
    resume = args.resume is not None
    with (
        _run_directory(args, out, recorded, seed=seed, resume=resume) as out,
        progress_bar() as bar,
    ):
        config = load_config(out / "config.yaml")
        task = bar.add_task(
            f"MOPSO {spec.n_particles}×{spec.n_iterations}", total=spec.n_iterations
        )
        result = plan.run(
            config,
            out,
            seed,
            resume=resume,
            progress=lambda done, total: bar.update(task, completed=done),
        )
        if args.animate:
            _animate(out)
    summary = result.summary
    table = Table(title=f"Optimal path: the pick of {summary['pareto_size']} on the front")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    for name, value in summary["pick"]["objectives"].items():
        table.add_row(name, f"{value:.4g}")
    table.add_row("feasible at 1 kHz", str(summary["pick"]["feasible"]))
    for name, value in summary["pick"]["min_margins"].items():
        table.add_row(f"least margin: {name}", f"{value:+.3f}")
    table.add_row("evaluations", str(summary["evaluations"]))
    table.add_row("wall [s]", f"{summary['wall_s']:.1f}")
    console.print(table)
    console.print(f"wrote {out}")
    if rejected := summary["pick"]["rejected_at_check"]:
        console.print(f"members {rejected} failed the 1 kHz re-check: the next best was taken")
    if not summary["pick"]["feasible"]:
        console.print("[yellow]the pick is not feasible at the re-check step[/yellow]")
        return EXIT_UNMET
    return 0


def _summary_table(title: str, summary: dict) -> Table:
    table = Table(title=title)
    for column in ["axis", "RMSE", "max |error|"]:
        table.add_column(column, justify="right")
    for axis, rmse in summary["rmse"].items():
        table.add_row(axis, f"{rmse:.4f}", f"{summary['max_error'][axis]:.4f}")
    return table


def cmd_simulate(args) -> int:
    from hexjax import xla_cpu
    from hexjax.jobs import simulate

    xla_cpu.prefer_sequential_kernels()  # before the first computation: see hexjax.xla_cpu

    if args.resume is not None and not args.all:
        raise InputError(f"--resume {args.resume}: only a report of every case (--all) resumes")
    if args.animate and args.all:
        raise InputError(
            "--animate: one run at a time; animate a case's folder with hexjax animate"
        )
    if args.all:
        resume = args.resume is not None
        out = args.resume if resume else args.out
        with _run_directory(args, out, None, seed=args.seed, resume=resume) as out:
            simulate.run_cases(
                args.config,
                out,
                plant=args.plant,
                seed=args.seed,
                resume=resume,
                progress=lambda name: console.print(f"running {name}"),
            )
        console.print(f"wrote {out / 'report.md'}")
        return 0
    config, title = simulate.configure(
        args.config,
        case=args.case,
        reference_csv=args.reference,
        controller_params=args.controller_params,
        plant=args.plant,
    )
    with _run_directory(args, args.out, config, seed=args.seed) as out:
        result = simulate.run_config(config, args.seed)
        summary = simulate.write_run(out, result, title)
        if args.animate:
            _animate(out)
    console.print(_summary_table(f"{title}: plate pose error (mm, deg)", summary))
    state = f"diverged at {summary['diverged_at_s']:.3f} s" if summary["diverged"] else "bounded"
    console.print(
        f"{state}; chattering {summary['chattering']:.4g} N·m/s; max |τ| "
        f"{summary['max_abs_torque_Nm']:.3g} N·m; compile {result.compile_s:.1f} s, "
        f"run {result.run_s:.2f} s"
    )
    console.print(f"wrote {out}")
    return EXIT_UNMET if summary["diverged"] else 0


def cmd_tune(args) -> int:
    from hexjax import xla_cpu
    from hexjax.jobs import tune

    xla_cpu.prefer_sequential_kernels()  # before the first computation: see hexjax.xla_cpu

    resume = args.resume is not None
    out = args.resume if resume else args.out
    config = load_config(f"{out}/config.yaml" if resume else args.config)
    recorded = None if resume else config
    steps = args.steps or config.tune.steps
    with (
        _run_directory(args, out, recorded, seed=args.seed, resume=resume) as out,
        progress_bar() as bar,
    ):
        task = bar.add_task("tuning (compiling)", total=steps)

        def progress(done, total, loss, grad_norm):
            description = f"tuning: loss {loss:.4f}, |grad| {grad_norm:.3g}"
            bar.update(task, completed=done, description=description)

        summary = tune.run(config, out, steps=steps, resume=resume, progress=progress)
    table = Table(title="Held-out cases: worst-axis RMSE (mm, deg) and chattering (N·m/s)")
    for column in ["case", "RMSE before", "RMSE after", "chattering before", "after"]:
        table.add_column(column, justify="right")
    for row in summary["held_out"]:
        before, after = row["before"], row["after"]
        table.add_row(
            row["case"],
            f"{before['worst_rmse']:.4f}",
            f"{after['worst_rmse']:.4f}",
            f"{before['chattering']:.4g}",
            f"{after['chattering']:.4g}",
        )
    console.print(table)
    console.print(f"wrote {out} (tuned parameters: {out / 'tuned.yaml'})")
    return 0


def _bench_table(summary: dict) -> Table:
    """One row per measured program: compile and run seconds, rate, cost, achieved rates."""
    table = Table(
        title=f"hexjax bench {summary['benchmark']}: {summary['device']}, {summary['dtype']}, "
        f"jax {summary['jax_version']}"
    )
    columns = ["program", "compile s", "run s", "rate", "FLOP/unit", "B/unit", "FLOP/s", "B/s"]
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
            format_si(achieved.get("flop_per_s"), "F/s") if achieved else "–",
            format_si(achieved.get("bytes_per_s"), "B/s") if achieved else "–",
        )
    return table


def _bench_notes(summary: dict) -> list[str]:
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


def cmd_bench(args) -> int:
    from hexjax import xla_cpu

    # Before the first computation (importing MJX makes one): the CPU runtime as the
    # measured command sets it.
    if args.benchmark in ("plan", "sweep"):
        xla_cpu.one_device_per_core()
    elif args.benchmark in ("simulate", "tune", "precision"):
        xla_cpu.prefer_sequential_kernels()
    from hexjax.jobs import bench

    jax.config.update("jax_enable_x64", args.dtype == "float64")
    gpu = jax.default_backend() != "cpu"
    config = load_config(args.config)
    out = args.out if args.out is not None else default_run_dir(f"bench-{args.benchmark}")
    with _run_directory(args, out, config, seed=args.seed) as out:
        profile = out / "profile" if args.profile else None
        common = dict(repeats=args.repeats, profile_dir=profile)
        if args.benchmark == "kinematics":
            summary = bench.kinematics_bench(
                config, args.poses, fk=args.fk, seed=args.seed, **common
            )
        elif args.benchmark == "plan":
            summary = bench.plan(
                config,
                args.particles,
                args.iterations,
                args.samples,
                evaluation_batch=args.evaluation_batch,
                seed=args.seed,
                **common,
            )
        elif args.benchmark == "simulate":
            batch = args.batch or (4096 if gpu else 16)
            summary = bench.simulate(config, batch, args.plant, **common)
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
            summary = bench.precision(
                config,
                args.candidates,
                out,
                reference=args.reference,
                seed=args.seed,
                repeats=args.repeats,
            )
        else:
            summary = bench.sweep(
                config,
                args.problems,
                args.particles,
                args.iterations,
                evaluation_batch=args.evaluation_batch,
                seed=args.seed,
                **common,
            )
        write_json(out / "summary.json", summary)
    if summary.get("programs"):
        console.print(_bench_table(summary))
    for line in _bench_notes(summary):
        console.print(line)
    console.print(f"wrote {out / 'summary.json'}")
    return 0


def _animate(run_dir, out=None, fps=None, speed=1.0, renderer="auto") -> None:
    """Animate the run in `run_dir` (`hexjax.jobs.animate`) and say what was written."""
    from hexjax.jobs import animate

    result = animate.run(run_dir, out, fps=fps, speed=speed, renderer=renderer)
    if result.fallback is not None:
        console.print(f"[yellow]{result.fallback}; drawn with matplotlib[/yellow]")
    pace = "true speed" if result.speed == 1 else f"{result.speed:.3g}× speed"
    console.print(
        f"wrote {result.path} ({result.frames} frames, {result.fps:.3g} fps, {pace}, "
        f"{result.renderer})"
    )


def cmd_animate(args) -> int:
    _animate(args.run_dir, args.out, args.fps, args.speed, args.renderer)
    return 0


def _join_processes(args) -> None:
    """`hexjax.sharding.join` if the command names a coordinator; before any computation."""
    from hexjax import sharding

    if args.coordinator is not None:
        if not 0 <= args.process_id < args.processes:
            raise InputError(
                f"--process-id {args.process_id}: between 0 and --processes {args.processes} − 1"
            )
        sharding.join(args.coordinator, args.processes, args.process_id)


def _sweep_run(args, config, definition: dict, job) -> tuple[Path, dict]:
    """A sweep's run: a new one (``config`` and ``definition`` recorded) or a resumed one."""
    from hexjax.jobs import sweep

    args.verb = f"sweep-{args.sweep}"
    resume = args.resume is not None
    if resume:
        manifest = read_manifest(args.resume)
        if manifest is None or manifest.get("verb") != args.verb:
            raise InputError(f"--resume {args.resume}: no {args.verb} run to continue there")
        definition = sweep.read_definition(args.resume)
    out = args.resume if resume else args.out
    recorded = None if resume else config
    with (
        _run_directory(args, out, recorded, seed=definition["seed"], resume=resume) as out,
        progress_bar() as bar,
    ):
        if not resume:
            sweep.write_definition(out, definition)
        # The config as recorded: a resume, which reads it back, continues the same problems.
        config = load_config(out / "config.yaml")
        task = bar.add_task(f"{args.verb}: chunks", total=None)
        summary = job.run(
            config,
            out,
            definition,
            progress=lambda done, total: bar.update(task, completed=done, total=total),
        )
        write_json(out / "summary.json", summary)
    return out, summary


def cmd_sweep_gains(args) -> int:
    from hexjax import xla_cpu
    from hexjax.jobs import gains, sweep
    from hexjax.jobs import simulate as simulate_job

    _join_processes(args)
    xla_cpu.one_device_per_core()  # before the first computation: see hexjax.xla_cpu
    config = None
    if args.resume is None:
        if not args.param:
            raise InputError("sweep gains: give at least one --param NAME=LO:HI:N[:log]")
        config, _ = simulate_job.configure(args.config, case=args.case)
        gains.gain_axes(config, [sweep.parse_axis(t, "--param") for t in args.param])
    definition = {"params": args.param, "tuned": args.tuned, "seed": args.seed, "chunk": args.chunk}
    out, summary = _sweep_run(args, config, definition, gains)
    best = summary["best"]
    shown = ", ".join(f"{k} {v:.4g}" for k, v in best.items() if k != "diverged")
    console.print(f"{summary['cells']} cells, {summary['diverged']} diverged; best: {shown}")
    console.print(f"wrote {out}")
    return 0


def cmd_sweep_plan(args) -> int:
    from hexjax import xla_cpu
    from hexjax.jobs import plan, sweep_plan

    _join_processes(args)
    xla_cpu.one_device_per_core()  # before the first computation: see hexjax.xla_cpu
    config = definition = None
    if args.resume is None:
        config = plan.with_overrides(
            load_config(args.config), n_particles=args.particles, n_iterations=args.iterations
        )
        seeds = list(range(args.seed, args.seed + args.seeds))
        definition = sweep_plan.definition(
            config, targets=args.targets, grid=args.grid, vary=args.vary, seeds=seeds
        )
        definition["seed"] = args.seed
    out, summary = _sweep_run(args, config, definition, sweep_plan)
    console.print(
        f"{summary['problems']} problems: {summary['feasible']} feasible picks, "
        f"{summary['unreachable']} unreachable"
    )
    console.print(f"wrote {out}")
    return 0


def cmd_export_mjcf(args) -> int:
    from hexjax import mjcf
    from hexjax.jobs import convert

    config = load_config(args.config)
    with _run_directory(args, args.out, config, seed=args.seed) as out:
        path = mjcf.write(convert.model(config), config.servo.torque_limit, out)
        write_json(out / "summary.json", {"mjcf": path.name})
        console.print(f"wrote {path} (open it with `python -m mujoco.viewer --mjcf {path}`)")
    return 0


def _run_options(p: argparse.ArgumentParser, default_out: str) -> None:
    """The options of every command that writes a run directory."""
    p.add_argument("--config", default=DEFAULT_CONFIG, help="YAML config (default %(default)s)")
    p.add_argument("--out", default=None, help=f"run directory (default {default_out})")
    p.add_argument("--seed", type=_seed, default=0, help="PRNG seed (default %(default)s)")
    p.add_argument("--force", action="store_true", help="write over a finished run in --out")
    p.add_argument("--debug", action="store_true", help="show tracebacks of errors")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hexjax",
        description="Model, plan and control a 6-RSS rotary Stewart platform, in JAX.",
    )
    sub = parser.add_subparsers(dest="verb", required=True)

    def verb(name, func, help, parent=sub):
        p = parent.add_parser(name, help=help, description=help)
        _run_options(p, "runs/<verb>-<time>")
        p.set_defaults(func=func)
        return p

    ws = verb(
        "workspace", cmd_workspace, "Workspace analysis: single-axis bounds, 6-D volume, slices."
    )
    ws.add_argument(
        "--samples", type=_count, default=1_000_000, help="Monte-Carlo poses (default %(default)s)"
    )

    verb("export-mjcf", cmd_export_mjcf, "Write the MuJoCo model (MJCF) of the config.")
    pl = verb("plan", cmd_plan, "Optimal path planning: B-spline trajectories by MOPSO.")
    pl.add_argument(
        "--target",
        type=_pose_mm_deg,
        default=None,
        help="target pose x,y,z,roll,pitch,yaw in mm and deg (default: the config's)",
    )
    pl.add_argument("--particles", type=_count, default=None, help="swarm size (default: config)")
    pl.add_argument("--iterations", type=_count, default=None, help="iterations (default: config)")
    pl.add_argument(
        "--no-polish", action="store_true", help="no gradient polish of the front (config: on)"
    )
    pl.add_argument(
        "--resume", default=None, metavar="DIR", help="continue the run in DIR from its checkpoint"
    )
    pl.add_argument("--animate", action="store_true", help="also write animation.gif of the pick")

    sim = verb("simulate", cmd_simulate, "Closed-loop SMC / ASMC runs (thesis Chapter 5.2).")
    which = sim.add_mutually_exclusive_group()
    which.add_argument("--case", default=None, help="case name in configs/cases/, or a case file")
    which.add_argument("--all", action="store_true", help="every case, and a markdown report")
    sim.add_argument(
        "--reference",
        default=None,
        metavar="CSV",
        help="pose path to track (columns t, x, y, z, roll, pitch, yaw; SI)",
    )
    sim.add_argument(
        "--controller-params",
        default=None,
        metavar="YAML",
        help="a `control:` section overriding the controller's parameters",
    )
    sim.add_argument(
        "--plant",
        choices=["analytic", "mjx"],
        default=None,
        help="plant (default: the case's or config's)",
    )
    sim.add_argument(
        "--resume", default=None, metavar="DIR", help="with --all: finish the report in DIR"
    )
    sim.add_argument(
        "--animate", action="store_true", help="also write animation.gif: plant and desired plate"
    )

    tu = verb("tune", cmd_tune, "Gradient tuning of the ASMC on the config's training cases.")
    tu.add_argument("--steps", type=_count, default=None, help="optimiser steps (default: config)")
    tu.add_argument(
        "--resume",
        default=None,
        metavar="DIR",
        help="continue the tuning in DIR from its checkpoint",
    )
    _bench_parsers(sub)
    an = sub.add_parser(
        "animate",
        help="Animate the motion of a plan or simulate run folder (GIF or MP4).",
        description="Animate the motion of a plan or simulate run folder (GIF or MP4).",
    )
    an.add_argument("run_dir", metavar="RUN_DIR", type=Path, help="a plan or simulate run folder")
    an.add_argument(
        "--out",
        default=None,
        type=Path,
        help="FILE.gif or FILE.mp4 (default RUN_DIR/animation.gif)",
    )
    an.add_argument(
        "--fps", type=_positive, default=None, help="frames per second (default 25; 50 if short)"
    )
    an.add_argument(
        "--speed", type=_positive, default=1.0, help="playback speed (default 1: true speed)"
    )
    an.add_argument(
        "--renderer",
        choices=["auto", "mujoco", "matplotlib"],
        default="auto",
        help="MuJoCo offscreen (EGL or OSMesa) or matplotlib; auto: MuJoCo where it renders",
    )
    an.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    an.set_defaults(func=cmd_animate)
    sw = sub.add_parser("sweep", help="Batched sweeps, sharded over the devices.")
    sweeps = sw.add_subparsers(dest="sweep", required=True)

    def sweep_verb(name, func, help):
        p = verb(name, func, help, parent=sweeps)
        p.add_argument("--resume", default=None, metavar="DIR", help="continue the sweep in DIR")
        p.add_argument(
            "--coordinator",
            default=None,
            metavar="HOST:PORT",
            help="run as one of several processes (hosts) that process 0 at HOST:PORT gathers",
        )
        p.add_argument("--processes", type=_count, default=1, help="with --coordinator: how many")
        p.add_argument(
            "--process-id", type=int, default=0, help="with --coordinator: this one's, from 0"
        )
        return p

    ga = sweep_verb("gains", cmd_sweep_gains, "A grid of controller parameters, closed loop.")
    ga.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=LO:HI:N[:log]",
        help="a controller parameter and its values (its name as in the config's control:)",
    )
    ga.add_argument("--case", default=None, help="case name in configs/cases/, or a case file")
    ga.add_argument(
        "--tuned", default=None, metavar="YAML", help="a tuned.yaml whose point to mark"
    )
    ga.add_argument(
        "--chunk", type=_count, default=128, help="cells per batched call (default %(default)s)"
    )
    sp = sweep_verb("plan", cmd_sweep_plan, "Many planning problems, batched MOPSO programs.")
    inputs = sp.add_mutually_exclusive_group()
    inputs.add_argument(
        "--targets", default=None, metavar="CSV", help="targets x_mm,y_mm,z_mm,roll_deg,… a row"
    )
    inputs.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="COORD=LO:HI:N",
        help="a grid over one or two target coordinates (x_mm …), the others at home",
    )
    inputs.add_argument(
        "--vary",
        action="append",
        default=[],
        metavar="KEY=LO:HI:N[:log]",
        help="a grid over config values, e.g. inertia.platform_mass_kg=2:6:5",
    )
    sp.add_argument("--seeds", type=_count, default=1, help="seeds a problem, from --seed")
    sp.add_argument("--particles", type=_count, default=None, help="swarm size (default: config)")
    sp.add_argument("--iterations", type=_count, default=None, help="iterations (default: config)")
    return parser


def _bench_parsers(sub) -> None:
    """`hexjax bench NAME`: one subcommand a benchmark, the run options shared."""
    help = "Measure a program on this device: compile and run time, XLA's cost, peaks."
    be = sub.add_parser("bench", help=help, description=help)
    names = be.add_subparsers(dest="benchmark", required=True, metavar="BENCHMARK")
    shared = argparse.ArgumentParser(add_help=False)
    _run_options(shared, "runs/bench-<name>-<time>")
    shared.add_argument(
        "--dtype", choices=["float64", "float32"], default="float64", help="default %(default)s"
    )
    shared.add_argument(
        "--repeats",
        type=_count,
        default=3,
        help="timed runs after the warm-up (default %(default)s)",
    )
    shared.add_argument(
        "--profile", action="store_true", help="also write a profile of one run to OUT/profile"
    )

    def benchmark(name, help):
        p = names.add_parser(name, help=help, description=help, parents=[shared])
        p.set_defaults(func=cmd_bench)
        return p

    ki = benchmark("kinematics", "Batched IK, margins and Jacobians, and Newton FK.")
    ki.add_argument(
        "--poses", type=_count, default=100_000, help="poses in the batch (default %(default)s)"
    )
    ki.add_argument(
        "--fk", action=argparse.BooleanOptionalAction, default=True, help="also FK (default on)"
    )
    pl = benchmark("plan", "The MOPSO planner and one batch of its evaluation.")
    pl.add_argument("--particles", type=_count, default=200, help="swarm (default %(default)s)")
    pl.add_argument("--iterations", type=_count, default=200, help="default %(default)s")
    pl.add_argument(
        "--samples", type=_count, default=1000, help="samples a trajectory (default %(default)s)"
    )
    sim = benchmark("simulate", "A vmapped batch of ASMC closed loops (the config's path).")
    sim.add_argument(
        "--batch", type=_count, default=None, help="rollouts (default 4096 on a GPU, 16 on a CPU)"
    )
    sim.add_argument("--plant", choices=["analytic", "mjx"], default="analytic")
    benchmark(
        "tune", "One tuning step of the config's training batch: loss, gradient."
    ).add_argument(
        "--gradient",
        choices=["forward", "reverse"],
        default=None,
        help="forward or checkpointed reverse mode (default: the config's tune.gradient)",
    )
    sw = benchmark("sweep", "Planning problems on a grid of targets as one batched program.")
    sw.add_argument("--problems", type=_count, default=64, help="default %(default)s")
    sw.add_argument("--particles", type=_count, default=200, help="swarm (default %(default)s)")
    sw.add_argument("--iterations", type=_count, default=200, help="default %(default)s")
    for p in (pl, sw):
        p.add_argument(
            "--evaluation-batch",
            type=_count,
            default=None,
            help="candidates evaluated together (default: the config's planner.evaluation_batch)",
        )
    pk = benchmark("peaks", "The device's copy bandwidth, matrix and FMA-chain FLOP/s.")
    pk.add_argument("--copy-mib", type=_count, default=None, help="default 1024 GPU, 128 CPU")
    pk.add_argument("--matmul-n", type=_count, default=None, help="default 8192 GPU, 1024 CPU")
    pk.add_argument("--fma-n", type=_count, default=None, help="default 2^26 GPU, 2^22 CPU")
    pk.add_argument("--fma-depth", type=_count, default=256, help="default %(default)s")
    pr = benchmark(
        "precision",
        "Objectives and tracking errors in --dtype, against another run's (float32 vs float64).",
    )
    pr.add_argument(
        "--candidates", type=_count, default=64, help="random candidates (default %(default)s)"
    )
    pr.add_argument(
        "--reference",
        type=Path,
        default=None,
        metavar="DIR",
        help="a `hexjax bench precision` run (e.g. float64) to compare with",
    )


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `hexjax` console script; returns the exit status (module docstring)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    jax.config.update("jax_enable_x64", True)
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exit_:  # argparse printed the usage and the bad argument
        return int(exit_.code or 0)
    if args.verb != "bench":  # a benchmark measures compilation: no cache
        cache_compilations()
    args.command, args.out_dir = ["hexjax", *argv], None
    if args.verb == "animate" or getattr(args, "animate", False):
        from hexjax.render_mujoco import choose_gl_backend

        choose_gl_backend()  # before anything imports mujoco, which fixes its OpenGL then
    try:
        return args.func(args)
    except InputError as err:
        if args.debug:
            raise
        console.print(f"[red]{err}[/red]")
        return EXIT_BAD_INPUT
    except (KeyboardInterrupt, Terminated) as err:
        how = "terminated" if isinstance(err, Terminated) else "interrupted"
        console.print(f"[yellow]{how}[/yellow]")
        _print_resume_hint(args)
        return err.exit_status if isinstance(err, Terminated) else EXIT_SIGINT


def _print_resume_hint(args) -> None:
    command = resume_command(args.out_dir) if args.out_dir is not None else None
    resumable = args.verb in ("plan", "tune", "sweep-gains", "sweep-plan")
    resumable = resumable or getattr(args, "all", False)
    if command is not None and resumable:
        console.print(f"resume with: {command}", soft_wrap=True)  # one line, to copy
    elif args.out_dir is not None:
        console.print(f"the partial run is in {args.out_dir}")


if __name__ == "__main__":
    sys.exit(main())
