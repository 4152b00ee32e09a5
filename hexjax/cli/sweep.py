"""`hexjax sweep gains` and `hexjax sweep plan`: batched sweeps, sharded over the devices (and
processes), resumable (`hexjax.jobs.sweep`, `hexjax.jobs.sweep_gains`, `hexjax.jobs.sweep_plan`)."""

from pathlib import Path

from hexjax.cli.common import console, progress_bar, run_directory, say_base_config, track
from hexjax.cli.options import (
    add_verb,
    case_option,
    check_seeds,
    config_file,
    count,
    planner_options,
    positive,
    resume_option,
)
from hexjax.config import load_config
from hexjax.errors import InputError
from hexjax.files.json_file import write_json
from hexjax.files.runs import manifest_of_run
from hexjax.runtime.limits import check_count


def add_parsers(sub) -> None:
    sw = sub.add_parser("sweep", help="Batched sweeps, sharded over the devices.")
    sweeps = sw.add_subparsers(dest="sweep", required=True)
    ga = _sweep_verb(sweeps, "gains", run_gains, "A grid of controller parameters, closed loop.")
    ga.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=LO:HI:N[:log]",
        help="a controller parameter and its values (its name as in the config's control:)",
    )
    case_option(ga)
    ga.add_argument(
        "--tuned", default=None, metavar="YAML", help="a tuned.yaml whose point to mark"
    )
    ga.add_argument(
        "--chunk", type=count, default=128, help="cells per batched call (default %(default)s)"
    )
    sp = _sweep_verb(sweeps, "plan", run_plan, "Many planning problems, batched MOPSO programs.")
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
    sp.add_argument("--seeds", type=count, default=1, help="seeds a problem, from --seed")
    planner_options(sp)


def _sweep_verb(sweeps, name, run, help):
    """A sweep: the run options, ``--resume`` and the options of a run over processes."""
    p = add_verb(sweeps, name, run, help)
    resume_option(p, "continue the sweep in DIR")
    p.add_argument(
        "--coordinator",
        default=None,
        metavar="HOST:PORT",
        help="run as one of several processes (hosts) that process 0 at HOST:PORT gathers",
    )
    p.add_argument("--processes", type=count, default=None, help="with --coordinator: how many")
    p.add_argument(
        "--process-id", type=int, default=None, help="with --coordinator: this one's, from 0"
    )
    p.add_argument(
        "--coordinator-timeout",
        type=positive,
        default=None,
        metavar="S",
        help="with --coordinator: seconds to wait for every process to join (default 60)",
    )
    return p


def _join_processes(args) -> None:
    """`hexjax.runtime.sharding.join` if the command names a coordinator; before any computation."""
    from hexjax.runtime import sharding

    options = ("processes", "process_id", "coordinator_timeout")
    given = [name for name in options if getattr(args, name) is not None]
    if args.coordinator is None:
        if given:
            options = " and ".join(f"--{name.replace('_', '-')}" for name in given)
            raise InputError(f"{options}: only with --coordinator HOST:PORT (a run over processes)")
        return
    if not {"processes", "process_id"} <= set(given):
        raise InputError("--coordinator: give --processes N and this process's --process-id")
    if not 0 <= args.process_id < args.processes:
        raise InputError(
            f"--process-id {args.process_id}: between 0 and --processes {args.processes} − 1"
        )
    timeout = args.coordinator_timeout or sharding.JOIN_TIMEOUT
    sharding.join(args.coordinator, args.processes, args.process_id, timeout)


def _sweep_run(args, config, definition: dict, job, check=None) -> tuple[Path, dict]:
    """A sweep's run: a new one (``config`` and ``definition`` recorded) or a resumed one;
    ``check(config, definition)``, if given, before its run folder is made or written."""
    from hexjax.jobs import sweep

    args.verb = f"sweep-{args.sweep}"
    resume = args.resume is not None
    if resume:
        manifest_of_run(args.resume, args.verb)
        agree = getattr(job, "definition_agrees", lambda definition: True)
        definition = sweep.read_definition(args.resume, job.DEFINITION_FIELDS, agree)
        config = load_config(Path(args.resume) / "config.yaml")
    if check is not None:
        check(config, definition)
    out = args.resume if resume else args.out
    recorded = None if resume else config
    with (
        run_directory(args, out, recorded, seed=definition["seed"], resume=resume) as out,
        progress_bar() as bar,
    ):
        if not resume:
            sweep.write_definition(out, definition)
        # The config as recorded: a resume, which reads it back, continues the same problems.
        config = load_config(out / "config.yaml")
        summary = job.run(
            config,
            out,
            definition,
            progress=track(bar, f"{args.verb}: chunks"),
            notice=lambda message: console.print(message, style="yellow"),
        )
        write_json(out / "summary.json", summary)
    return out, summary


def run_gains(args) -> int:
    from hexjax.jobs import simulate as simulate_job
    from hexjax.jobs import sweep_gains
    from hexjax.runtime import platforms, xla_cpu

    _join_processes(args)
    xla_cpu.one_device_per_core()  # before the first computation: see hexjax.runtime.xla_cpu
    platforms.start()  # a JAX_PLATFORMS that cannot start here: exit 2, before any work
    config = None
    if args.resume is None:
        if not args.param:
            raise InputError("sweep gains: give at least one --param NAME=LO:HI:N[:log]")
        if args.case is not None:
            say_base_config(args, args.case)
        config, _ = simulate_job.configure(args.config, case=args.case)
    definition = {"params": args.param, "tuned": args.tuned, "seed": args.seed, "chunk": args.chunk}
    out, summary = _sweep_run(args, config, definition, sweep_gains, sweep_gains.check)
    best = summary["best"]
    shown = ", ".join(f"{k} {v:.4g}" for k, v in best.items() if k != "diverged")
    console.print(f"{summary['cells']} cells, {summary['diverged']} diverged; best: {shown}")
    if flat := summary["flat"]:
        values = ", ".join(f"{name} {value:.6g}" for name, value in flat.items())
        console.print(f"flat over the grid (constant up to round-off): {values}", style="yellow")
    console.print(f"wrote {out}")
    return 0


def run_plan(args) -> int:
    from hexjax.jobs import plan_problem, sweep, sweep_plan
    from hexjax.runtime import platforms, xla_cpu

    _join_processes(args)
    xla_cpu.one_device_per_core()  # before the first computation: see hexjax.runtime.xla_cpu
    xla_cpu.older_fusion_emitters()
    platforms.start()
    config = definition = None
    if args.resume is None:
        config = plan_problem.with_overrides(
            load_config(config_file(args)),
            n_particles=args.particles,
            n_iterations=args.iterations,
            search_dtype=args.dtype,
        )
        check_seeds(args.seed, args.seeds, f"--seeds {args.seeds}")
        check_count(args.seeds, sweep.MAX_CELLS, "--seeds", sweep.SPLIT)
        seeds = list(range(args.seed, args.seed + args.seeds))
        definition = sweep_plan.definition(
            config, targets=args.targets, grid=args.grid, vary=args.vary, seeds=seeds
        )
        definition["seed"] = args.seed
    out, summary = _sweep_run(args, config, definition, sweep_plan)
    console.print(
        f"problems: {summary['problems']}, feasible picks: {summary['feasible']}, "
        f"unreachable: {summary['unreachable']}"
    )
    bounds = summary["decision_bounds"]
    if bounds["fastest_at_interval_lower"]:
        lower = bounds["interval_s"][0]
        console.print(
            f"the fastest feasible motion has a knot interval at planner.interval_s's lower "
            f"bound ({lower:g} s) in {bounds['fastest_at_interval_lower']} of "
            f"{summary['problems']} problems, every one in {bounds['fastest_at_box_floor']}: "
            "there its time may be the decision box's, not the servo limits'",
            style="yellow",
        )
    console.print(f"wrote {out}")
    return 0
