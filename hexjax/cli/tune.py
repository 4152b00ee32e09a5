"""`hexjax tune`: gradient tuning of the ASMC on the config's training cases
(`hexjax.jobs.tune`)."""

from rich.table import Table

from hexjax.cli.common import console, progress_bar, run_directory
from hexjax.cli.options import add_verb, check_seeds, config_file, count, resume_option
from hexjax.config import load_config, with_overlay
from hexjax.files.runs import manifest_of_run


def add_parsers(sub) -> None:
    p = add_verb(sub, "tune", run, "Gradient tuning of the ASMC on the config's training cases.")
    p.add_argument("--steps", type=count, default=None, help="optimiser steps (default: config)")
    resume_option(p, "continue the tuning in DIR from its checkpoint")


def run(args) -> int:
    from hexjax.jobs import tune
    from hexjax.runtime import platforms, xla_cpu

    xla_cpu.prefer_sequential_kernels()  # before the first computation: see hexjax.runtime.xla_cpu
    platforms.start()  # a JAX_PLATFORMS that cannot start here: exit 2, before any work

    resume = args.resume is not None
    out = args.resume if resume else args.out
    manifest = manifest_of_run(out, "tune") if resume else None
    seed = manifest.get("seed", 0) if resume else args.seed  # a resume keeps the run's noise
    config = load_config(f"{out}/config.yaml" if resume else config_file(args))
    if args.steps is not None:  # recorded in the run's config.yaml, which a resume reads
        config = with_overlay(config, {"tune": {"steps": args.steps}})
    tune.check_sizes(config)  # a case that cannot be read or run fails here, before the run
    check_seeds(seed, tune.noise_seeds(config), "the cases' and plants' sensor noises")
    recorded = None if resume else config
    steps = config.tune.steps
    with (
        run_directory(args, out, recorded, seed=seed, resume=resume) as out,
        progress_bar() as bar,
    ):
        task = bar.add_task("tuning (compiling)", total=steps)

        def progress(done, total, loss, grad_norm):
            description = f"tuning: loss {loss:.4f}, |grad| {grad_norm:.3g}"
            bar.update(task, completed=done, total=total, description=description)

        summary = tune.run(config, out, steps=steps, resume=resume, seed=seed, progress=progress)
    if summary["held_out"]:
        console.print(_cases_table(summary["held_out"]))
    if summary["held_out_plants"] is not None:
        console.print(_plants_table(summary["held_out_plants"]))
        if "rates_ablation" in summary["held_out_plants"]:
            console.print(_ablation_table(summary["held_out_plants"]["rates_ablation"]))
    console.print(f"wrote {out} (tuned parameters: {out / 'tuned.yaml'})")
    return 0


def _cases_table(rows: list[dict]) -> Table:
    """The held-out cases' worst-axis RMSE and chattering, before and after."""
    table = Table(title="Held-out cases: worst-axis RMSE (mm, deg) and chattering (N·m/s)")
    for column in ["case", "RMSE before", "RMSE after", "chattering before", "after"]:
        table.add_column(column, justify="right")
    for row in rows:
        before, after = row["before"], row["after"]
        table.add_row(
            row["case"],
            f"{before['worst_rmse']:.4f}",
            f"{after['worst_rmse']:.4f}",
            f"{before['chattering']:.4g}",
            f"{after['chattering']:.4g}",
        )
    return table


def _plants_table(plants: dict) -> Table:
    """The held-out plants' ratios: median, 10th percentile (90th for chattering), worst."""
    dominated = f"{100 * plants['dominated_fraction']:.0f} %"
    table = Table(title=f"{plants['plants']} held-out plants: the tuned dominate on {dominated}")
    for column in ["ratio", "median", "10th / 90th percentile", "worst"]:
        table.add_column(column, justify="right")
    rmse, chatter = plants["rmse_ratio"], plants["chattering_ratio"]
    table.add_row("RMSE, before / after", *(f"{rmse[k]:.3g}" for k in ("median", "p10", "worst")))
    table.add_row(
        "chattering, after / before", *(f"{chatter[k]:.3g}" for k in ("median", "p90", "worst"))
    )
    return table


def _ablation_table(ablation: dict) -> Table:
    """`tune.rates_ablation`: the rates tuned and held, on the held-out plants that change."""
    plants = ablation["rates tuned"]["plants"]
    table = Table(title=f"Adaptive rates tuned or held: {plants} held-out plants that change")
    for column in [
        "tuning",
        "α1, α2",
        "loss",
        "RMSE ratio: median, worst",
        "chattering ratio: median, worst",
    ]:
        table.add_column(column, justify="right")
    for name, row in ablation.items():
        rmse, chatter = row["rmse_ratio"], row["chattering_ratio"]
        table.add_row(
            name,
            f"{row['kp_rate']:.4g}, {row['kd_rate']:.4g}",
            f"{row['loss']:.4g}",
            f"{rmse['median']:.4g}, {rmse['worst']:.4g}",
            f"{chatter['median']:.4g}, {chatter['worst']:.4g}",
        )
    return table
