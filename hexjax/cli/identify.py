"""`hexjax identify`: the plant's parameters fitted to recordings (`hexjax.jobs.identify`)."""

from rich.table import Table

from hexjax.cli.common import console, progress_bar, run_directory
from hexjax.cli.options import add_verb, config_file
from hexjax.config import load_config


def add_parsers(sub) -> None:
    p = add_verb(sub, "identify", run, "Fit the plant's parameters to recorded runs.")
    p.add_argument(
        "recordings",
        nargs="+",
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


def run(args) -> int:
    from hexjax.jobs import identify
    from hexjax.runtime import platforms, xla_cpu

    xla_cpu.prefer_sequential_kernels()  # before the first computation: see hexjax.runtime.xla_cpu
    platforms.start()  # a JAX_PLATFORMS that cannot start here: exit 2, before any work

    config = load_config(config_file(args))
    paths = [*args.recordings, *([args.held_out] if args.held_out else [])]
    recordings, dt = identify.read_recordings(paths)  # a bad file fails here, before the folder
    _, _, settings = identify.problem(config, dt)
    identify.check_lengths(paths, recordings, settings.window_steps)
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
            f"held-out prediction RMS: {held['identified_rms_deg']:.4g} deg identified, "
            f"{held['nominal_rms_deg']:.4g} deg nominal"
        )
    console.print(f"wrote {out} (identified config: {out / 'identified.yaml'})")
    return 0
