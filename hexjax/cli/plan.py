"""`hexjax plan`: optimal path planning by MOPSO (`hexjax.jobs.plan`)."""

from rich.table import Table

from hexjax.cli.animate import animate_run
from hexjax.cli.common import EXIT_UNMET, console, progress_bar, run_directory
from hexjax.cli.options import (
    add_verb,
    config_file,
    planner_options,
    pose_mm_deg,
    resume_option,
)
from hexjax.config import load_config
from hexjax.files.runs import manifest_of_run


def add_parsers(sub) -> None:
    p = add_verb(sub, "plan", run, "Optimal path planning: B-spline trajectories by MOPSO.")
    p.add_argument(
        "--target",
        type=pose_mm_deg,
        default=None,
        help="target pose x,y,z,roll,pitch,yaw in mm and deg (default: the config's); one "
        "that starts with a minus sign as --target=-50,0,0,0,0,0",
    )
    planner_options(p)
    p.add_argument(
        "--no-polish", action="store_true", help="no gradient polish of the front (config: on)"
    )
    resume_option(p, "continue the run in DIR from its checkpoint")
    p.add_argument("--animate", action="store_true", help="also write animation.gif of the pick")


def run(args) -> int:
    from hexjax.jobs import plan, plan_problem
    from hexjax.runtime import platforms, xla_cpu

    xla_cpu.one_device_per_core()  # before the first computation: see hexjax.runtime.xla_cpu
    xla_cpu.older_fusion_emitters()
    platforms.start()  # a JAX_PLATFORMS that cannot start here: exit 2, before any work

    if args.resume is not None:
        out, manifest = args.resume, manifest_of_run(args.resume, "plan")
        config, seed = load_config(f"{out}/config.yaml"), manifest.get("seed") or 0
    else:
        out, seed = args.out, args.seed
        config = plan_problem.with_overrides(
            load_config(config_file(args)),
            target_mm_deg=args.target,
            n_particles=args.particles,
            n_iterations=args.iterations,
            polish=False if args.no_polish else None,
            search_dtype=args.dtype,
        )
    plan_problem.planning_problem(config)  # an unreachable target fails here, before the run
    spec = config.planner
    # A resumed run keeps its directory's config.yaml; a new one plans with the config.yaml
    # it writes, so that a resume from that file continues exactly the same problem.
    recorded = None if args.resume is not None else config
    resume = args.resume is not None
    with (
        run_directory(args, out, recorded, seed=seed, resume=resume) as out,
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
            animate_run(out)
    summary = result.summary
    table = Table(title=f"Optimal path: the pick of {summary['pareto_size']} on the front")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    for name, value in summary["pick"]["objectives"].items():
        table.add_row(name, f"{value:.4g}")
    table.add_row("feasible at 1 kHz", str(summary["pick"]["feasible"]))
    for name, value in summary["pick"]["min_margins"].items():
        table.add_row(f"least margin: {name}", f"{value:+.3f}")
    bounds = summary["decision_bounds"]
    interval_lo = bounds["interval_s"][0]
    table.add_row(
        f"on the box: members with a Δt at {interval_lo:g} s",
        f"{bounds['members']['interval']['lower']} of {summary['pareto_size']}",
    )
    pick_at_lower = bounds["pick"]["interval"]["lower"]
    table.add_row(f"on the box: the pick's Δt at {interval_lo:g} s", str(len(pick_at_lower)))
    if fastest := bounds["fastest_feasible"]:
        table.add_row(
            f"on the box: the fastest's Δt at {interval_lo:g} s",
            f"{len(fastest['interval']['lower'])} ({fastest['time_s']:.4g} s)",
        )
    if polished := summary.get("polish"):
        table.add_row(
            "polish: members improved", f"{polished['accepted']} of {polished['members']}"
        )
        if climbed := polished.get("hypervolume"):
            table.add_row(
                "polish: hypervolume climbed",
                f"{climbed['before']:.4f} -> {climbed['after']:.4f}",
            )
        if polished.get("gap_rays"):
            table.add_row(
                "polish: gaps filled", f"{polished['gap_members']} of {polished['gap_rays']}"
            )
    table.add_row("evaluations", str(summary["evaluations"]))
    table.add_row("wall [s]", f"{summary['wall_s']:.1f}")
    console.print(table)
    console.print(f"wrote {out}")
    if not summary["pick"]["feasible"]:
        console.print(
            f"no member of the front is feasible at the re-check step ({summary['pareto_feasible']}"
            f" of {summary['pareto_size']} feasible at full fidelity); the pick is the least bad",
            style="yellow",
        )
        return EXIT_UNMET
    if pick_at_lower:
        console.print(
            f"the pick's {', '.join(pick_at_lower)} {'sits' if len(pick_at_lower) == 1 else 'sit'}"
            f" at planner.interval_s's lower bound "
            f"({interval_lo:g} s): its time may be the decision box's, not the servo limits'",
            style="yellow",
        )
    if rejected := summary["pick"]["rejected_at_check"]:
        console.print(f"members {rejected} failed the 1 kHz re-check: the next best was taken")
    return 0
