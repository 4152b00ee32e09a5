"""`hexjax workspace`: single-axis bounds, the 6-D volume and slices (`hexjax.jobs.workspace`)."""

from rich.table import Table

from hexjax.cli.common import console, progress_bar, run_directory, track
from hexjax.cli.options import add_verb, config_file, count
from hexjax.config import load_config
from hexjax.runtime.limits import check_count

MAX_SAMPLES = 10**9  # Monte-Carlo poses a box: 10⁴ chunks


def add_parsers(sub) -> None:
    help = "Workspace analysis: single-axis bounds, 6-D volume, slices."
    p = add_verb(sub, "workspace", run, help)
    p.add_argument(
        "--samples", type=count, default=1_000_000, help="Monte-Carlo poses (default %(default)s)"
    )


def run(args) -> int:
    from hexjax.jobs import workspace as job
    from hexjax.mechanism.workspace import AXES, LIMIT_NAMES, SAMPLE_CHUNK, sampled_count

    config = load_config(config_file(args))
    check_count(args.samples, MAX_SAMPLES, "--samples", "fewer poses, or several runs (--seed)")
    sampled = sampled_count(args.samples)
    if sampled != args.samples:  # summary.json's n_samples says it too
        console.print(
            f"--samples {args.samples}: {sampled} poses a box, rounded up to whole chunks of "
            f"{SAMPLE_CHUNK}",
            style="yellow",
        )
    with run_directory(args, args.out, config, seed=args.seed) as out:
        with progress_bar() as bar:
            report = job.run(config, out, args.seed, args.samples, lambda d: track(bar, d))
        if report.home_violations:
            console.print(
                f"warning: the home pose itself violates {', '.join(report.home_violations)}; "
                "every single-axis bound is 0",
                style="yellow",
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
