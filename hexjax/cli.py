"""The `hexjax` command line: parse, run a job, write the run directory. Nothing else."""

import argparse
import sys

import jax
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table

from hexjax.compilation_cache import cache_compilations
from hexjax.config import load_config
from hexjax.errors import InputError
from hexjax.runs import run_directory, write_json

DEFAULT_CONFIG = "configs/thesis.yaml"
console = Console()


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


def cmd_workspace(args) -> None:
    from hexjax.jobs import workspace as job
    from hexjax.workspace import AXES, LIMIT_NAMES

    config = load_config(args.config)
    with run_directory("workspace", args.out, config, seed=args.seed) as out:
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


def _pose_mm_deg(text: str) -> list[float]:
    """Six comma-separated numbers: x, y, z mm and roll, pitch, yaw deg."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 6:
        raise argparse.ArgumentTypeError(f"{text!r}: expected x,y,z,roll,pitch,yaw (mm, deg)")
    return values


def cmd_plan(args) -> None:
    from hexjax import xla_cpu
    from hexjax.jobs import plan

    xla_cpu.one_device_per_core()  # before the first computation: see hexjax.xla_cpu

    if args.resume is not None:
        out, config = args.resume, load_config(f"{args.resume}/config.yaml")
        seed = plan.checkpoint_seed(out)
    else:
        out, seed = args.out, args.seed
        config = plan.with_overrides(
            load_config(args.config),
            target_mm_deg=args.target,
            n_particles=args.particles,
            n_iterations=args.iterations,
        )
    plan.planning_problem(config)  # an unreachable target fails here, before the run
    spec = config.planner
    # A resumed run keeps its directory's config.yaml; a new one plans with the config.yaml
    # it writes, so that a resume from that file continues exactly the same problem.
    recorded = None if args.resume is not None else config
    with run_directory("plan", out, recorded, seed=seed) as out, progress_bar() as bar:
        config = load_config(out / "config.yaml")
        task = bar.add_task(
            f"MOPSO {spec.n_particles}×{spec.n_iterations}", total=spec.n_iterations
        )
        result = plan.run(
            config,
            out,
            seed,
            resume=args.resume is not None,
            progress=lambda done, total: bar.update(task, completed=done),
        )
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


def _summary_table(title: str, summary: dict) -> Table:
    table = Table(title=title)
    for column in ["axis", "RMSE", "max |error|"]:
        table.add_column(column, justify="right")
    for axis, rmse in summary["rmse"].items():
        table.add_row(axis, f"{rmse:.4f}", f"{summary['max_error'][axis]:.4f}")
    return table


def cmd_simulate(args) -> None:
    from hexjax import xla_cpu
    from hexjax.jobs import simulate

    xla_cpu.prefer_sequential_kernels()  # before the first computation: see hexjax.xla_cpu

    if args.all:
        with run_directory("simulate", args.out, None, seed=args.seed) as out:
            simulate.run_cases(
                args.config,
                out,
                plant=args.plant,
                seed=args.seed,
                progress=lambda name: console.print(f"running {name}"),
            )
        console.print(f"wrote {out / 'report.md'}")
        return
    config, title = simulate.configure(
        args.config,
        case=args.case,
        reference_csv=args.reference,
        controller_params=args.controller_params,
        plant=args.plant,
    )
    with run_directory("simulate", args.out, config, seed=args.seed) as out:
        result = simulate.run_config(config, args.seed)
        summary = simulate.write_run(out, result, title)
    console.print(_summary_table(f"{title}: plate pose error (mm, deg)", summary))
    state = f"diverged at {summary['diverged_at_s']:.3f} s" if summary["diverged"] else "bounded"
    console.print(
        f"{state}; chattering {summary['chattering']:.4g} N·m/s; max |τ| "
        f"{summary['max_abs_torque_Nm']:.3g} N·m; compile {result.compile_s:.1f} s, "
        f"run {result.run_s:.2f} s"
    )
    console.print(f"wrote {out}")


def cmd_export_mjcf(args) -> None:
    from hexjax import mjcf
    from hexjax.jobs import convert

    config = load_config(args.config)
    with run_directory("export-mjcf", args.out, config, seed=args.seed) as out:
        path = mjcf.write(convert.model(config), config.servo.torque_limit, out)
        write_json(out / "summary.json", {"mjcf": path.name})
        console.print(f"wrote {path} (open it with `python -m mujoco.viewer --mjcf {path}`)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hexjax",
        description="Model, plan and control a 6-RSS rotary Stewart platform, in JAX.",
    )
    sub = parser.add_subparsers(dest="verb", required=True)

    def verb(name, func, help):
        p = sub.add_parser(name, help=help, description=help)
        p.add_argument("--config", default=DEFAULT_CONFIG, help="YAML config (default %(default)s)")
        p.add_argument("--out", default=None, help="run directory (default runs/<verb>-<time>)")
        p.add_argument("--seed", type=int, default=0, help="PRNG seed (default %(default)s)")
        p.set_defaults(func=func)
        return p

    ws = verb(
        "workspace", cmd_workspace, "Workspace analysis: single-axis bounds, 6-D volume, slices."
    )
    ws.add_argument(
        "--samples", type=int, default=1_000_000, help="Monte-Carlo poses (default %(default)s)"
    )

    verb("export-mjcf", cmd_export_mjcf, "Write the MuJoCo model (MJCF) of the config.")
    pl = verb("plan", cmd_plan, "Optimal path planning: B-spline trajectories by MOPSO.")
    pl.add_argument(
        "--target",
        type=_pose_mm_deg,
        default=None,
        help="target pose x,y,z,roll,pitch,yaw in mm and deg (default: the config's)",
    )
    pl.add_argument("--particles", type=int, default=None, help="swarm size (default: config)")
    pl.add_argument("--iterations", type=int, default=None, help="iterations (default: config)")
    pl.add_argument(
        "--resume", default=None, metavar="DIR", help="continue the run in DIR from its checkpoint"
    )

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
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `hexjax` console script; returns the exit status."""
    jax.config.update("jax_enable_x64", True)
    cache_compilations()
    args = build_parser().parse_args(argv)
    try:
        args.func(args)
    except InputError as err:
        console.print(f"[red]{err}[/red]")
        return 2
    except KeyboardInterrupt:
        console.print("[yellow]interrupted[/yellow]")
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
