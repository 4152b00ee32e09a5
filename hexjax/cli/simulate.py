"""`hexjax simulate`: closed-loop SMC / ASMC runs, one case or every case's report
(`hexjax.jobs.simulate`)."""

from rich.table import Table

from hexjax.cli.animate import animate_run
from hexjax.cli.common import EXIT_UNMET, console, run_directory, say_base_config
from hexjax.cli.options import add_verb, case_option, resume_option
from hexjax.errors import InputError
from hexjax.files.runs import manifest_of_run


def add_parsers(sub) -> None:
    p = add_verb(sub, "simulate", run, "Closed-loop SMC / ASMC runs (thesis Chapter 5.2).")
    which = p.add_mutually_exclusive_group()
    case_option(which)
    which.add_argument("--all", action="store_true", help="every case, and a markdown report")
    p.add_argument(
        "--reference",
        default=None,
        metavar="CSV",
        help="pose path to track (columns t, x, y, z, roll, pitch, yaw; SI); with --all, in "
        "place of case 4's planned path",
    )
    p.add_argument(
        "--controller-params",
        default=None,
        metavar="YAML",
        help="a `control:` section overriding the controller's parameters (with --all, "
        "every case's)",
    )
    p.add_argument(
        "--plant",
        choices=["analytic", "mjx"],
        default=None,
        help="plant (default: the case's or config's)",
    )
    resume_option(p, "with --all: finish the report in DIR")
    p.add_argument(
        "--animate", action="store_true", help="also write animation.gif: plant and desired plate"
    )


def _summary_table(title: str, summary: dict) -> Table:
    table = Table(title=title)
    for column in ["axis", "RMSE", "max |error|"]:
        table.add_column(column, justify="right")
    for axis, rmse in summary["rmse"].items():
        table.add_row(axis, f"{rmse:.4f}", f"{summary['max_error'][axis]:.4f}")
    return table


def run(args) -> int:
    from hexjax.files.pose_csv import read_pose_csv
    from hexjax.jobs import simulate
    from hexjax.runtime import platforms, xla_cpu

    xla_cpu.prefer_sequential_kernels()  # before the first computation: see hexjax.runtime.xla_cpu
    platforms.start()  # a JAX_PLATFORMS that cannot start here: exit 2, before any work

    if args.resume is not None and not args.all:
        raise InputError(f"--resume {args.resume}: only a report of every case (--all) resumes")
    if args.animate and args.all:
        raise InputError(
            "--animate: one run at a time; animate a case's folder with hexjax animate"
        )
    if args.all:
        # What every case shares fails here, before the run; a case's own problem is reported.
        simulate.configure(args.config, controller_params=args.controller_params)
        say_base_config(args, simulate.CASE_TABLES[0][1][0])  # every case is on one base
        if args.reference is not None:
            read_pose_csv(args.reference)
        resume = args.resume is not None
        if resume:
            manifest_of_run(args.resume, "simulate")  # a report of every case, not another run
        out = args.resume if resume else args.out
        with run_directory(args, out, None, seed=args.seed, resume=resume) as out:
            summaries, problems = simulate.run_cases(
                args.config,
                out,
                reference_csv=args.reference,
                controller_params=args.controller_params,
                plant=args.plant,
                seed=args.seed,
                resume=resume,
                progress=lambda name: console.print(f"running {name}"),
            )
        for name, why in problems.items():
            console.print(f"{name} did not run: {why}", style="yellow")
        diverged = {name: s["diverged_at_s"] for name, s in summaries.items() if s["diverged"]}
        for name, at in diverged.items():
            console.print(f"{name} diverged at {at:.3f} s", style="yellow")
        console.print(f"wrote {out / 'report.md'}")
        return EXIT_UNMET if diverged else 0
    if args.case is not None:
        say_base_config(args, args.case)
    config, title = simulate.configure(
        args.config,
        case=args.case,
        reference_csv=args.reference,
        controller_params=args.controller_params,
        plant=args.plant,
    )
    with run_directory(args, args.out, config, seed=args.seed) as out:
        result = simulate.run_config(config, args.seed)
        summary = simulate.write_run(out, result, title)
        if args.animate:
            animate_run(out)
    console.print(_summary_table(f"{title}: plate pose error (mm, deg)", summary))
    state = f"diverged at {summary['diverged_at_s']:.3f} s" if summary["diverged"] else "bounded"
    console.print(
        f"{state}; chattering {summary['chattering']:.4g} N·m/s; max |τ| "
        f"{summary['max_abs_torque_Nm']:.3g} N·m; compile {result.compile_s:.1f} s, "
        f"run {result.run_s:.2f} s"
    )
    console.print(f"wrote {out}")
    return EXIT_UNMET if summary["diverged"] else 0
