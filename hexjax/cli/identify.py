"""`hexjax identify`: the plant's parameters fitted to recordings (`hexjax.jobs.identify`); with
`--design-excitation`, a motion to record for the fit instead (`hexjax.jobs.excitation`)."""

from rich.table import Table

from hexjax.cli.common import console, progress_bar, run_directory
from hexjax.cli.options import add_verb, config_file
from hexjax.config import load_config
from hexjax.errors import InputError


def add_parsers(sub) -> None:
    p = add_verb(
        sub,
        "identify",
        run,
        "Fit the plant's parameters to recorded runs; or, with --design-excitation, design "
        "a motion to record for the fit.",
    )
    p.add_argument(
        "recordings",
        nargs="*",
        metavar="RECORDING.csv",
        help="columns t, q1…q6 (rad; or q_enc1…6, q1_deg…), tau1…tau6 (N·m), optional "
        "x…yaw (SI); a simulate run's trajectory.csv is one",
    )
    p.add_argument(
        "--held-out",
        default=None,
        metavar="CSV",
        help="a recording not fitted, whose prediction error is reported",
    )
    p.add_argument(
        "--design-excitation",
        action="store_true",
        help="no fit: design the B-spline motion within the planner's limits that the fit "
        "learns most from (the config's identify.excitation), written as trajectory.csv",
    )


def check_arguments(args) -> None:
    """Refuse recordings with --design-excitation, and none without it.

    Raises:
      InputError: naming the arguments.
    """
    if args.design_excitation and (args.recordings or args.held_out):
        given = " ".join([*args.recordings, *(["--held-out"] if args.held_out else [])])
        raise InputError(
            f"--design-excitation designs a motion to record: no recording to fit (given: {given})"
        )
    if not args.design_excitation and not args.recordings:
        raise InputError("give at least one RECORDING.csv to fit, or --design-excitation")


def run(args) -> int:
    from hexjax.jobs import identify
    from hexjax.runtime import platforms, xla_cpu

    check_arguments(args)
    if args.design_excitation:  # a swarm, dealt out over the cores as `hexjax plan` does
        xla_cpu.one_device_per_core()
    xla_cpu.prefer_sequential_kernels()  # before the first computation: see hexjax.runtime.xla_cpu
    platforms.start()  # a JAX_PLATFORMS that cannot start here: exit 2, before any work

    config = load_config(config_file(args))
    if args.design_excitation:
        return design_excitation(args, config)
    paths = [*args.recordings, *([args.held_out] if args.held_out else [])]
    recordings, dt = identify.read_recordings(paths)  # a bad file fails here, before the folder
    _, _, settings = identify.problem(config, dt)
    identify.check_lengths(config, paths, recordings, settings, dt, held_out=bool(args.held_out))
    with run_directory(args, args.out, config, seed=args.seed) as out, progress_bar() as bar:
        task = bar.add_task("identifying (compiling)", total=settings.iterations)

        def progress(done, cost):
            bar.update(task, completed=done, description=f"identifying: cost {cost:.6g}")

        summary, rows = identify.run(
            config, args.recordings, out, held_out=args.held_out, progress=progress
        )
    table = Table(title="Identified plant: estimate ± σ")
    for column in ["parameter", "estimate", "σ", "unit", "identified"]:
        table.add_column(column, justify="right")
    for row in rows:
        sigma = "—" if row["sigma"] is None else f"{row['sigma']:.3g}"
        ok = "yes" if row["identified"] else "NO"
        table.add_row(row["name"], f"{row['estimate']:.6g}", sigma, row["unit"], ok)
    console.print(table)
    for d in summary["unidentified_directions"]:
        parts = ", ".join(f"{w:+.2f} {n}" for n, w in d["components"].items())
        console.print(
            f"unidentifiable direction (singular value {d['singular_value']:.3g}): {parts}"
        )
    if summary["held_out"] is not None:
        held = summary["held_out"]
        console.print(
            f"held-out prediction RMS ({held['window_s']:g} s windows): "
            f"{held['identified_rms_deg']:.4g} deg identified, {held['nominal_rms_deg']:.4g} deg "
            "nominal"
        )
    console.print(f"wrote {out} (identified config: {out / 'identified.yaml'})")
    return 0


def design_excitation(args, config) -> int:
    """`hexjax identify --design-excitation`: `hexjax.jobs.excitation`, its figures printed."""
    from hexjax.jobs import excitation

    excitation.design_problem(
        config
    )  # a duration shorter than a window fails here, before the folder
    iterations = config.identify.excitation.iterations
    with run_directory(args, args.out, config, seed=args.seed) as out, progress_bar() as bar:
        task = bar.add_task("designing the excitation (compiling)", total=iterations)

        def progress(done, total):
            bar.update(task, completed=done, description="designing the excitation")

        summary = excitation.run(config, out, args.seed, progress=progress)
    table = Table(title="Information of the fit (log det, nats) and its weakest direction")
    for column in ["motion", "log det", "weakest singular value", "along"]:
        table.add_column(column, justify="right")
    for label, key in (("default multi-sine", "default_multisine"), ("designed", "designed")):
        motion = summary[key]
        weakest = motion["weakest_directions"][0]
        along = ", ".join(f"{w:+.2f} {n}" for n, w in weakest["components"].items())
        table.add_row(
            label, f"{motion['log_information']:.4g}", f"{weakest['singular_value']:.4g}", along
        )
    console.print(table)
    console.print(f"wrote {out} (the motion to record: {out / 'trajectory.csv'})")
    return 0
