"""The trade-off of tuning: tracking against chattering on held-out plants, over the chattering
constraint's limit (issue 34's fallback deliverable).

`hexjax tune` once for each `tune.chattering_limit` (and once without the constraint), the
rest of the config's `tune:` section as it is (it needs a `distribution` with held-out plants);
each tuning judged on the same held-out plants (`hexjax.jobs.tune_plants.held_out_plants`). The
frontier is each tuning's median RMSE ratio (before / after: > 1 tracks better) against its
median chattering ratio (after / before: ≤ 1.05 is the issue's "no more chatter"), with the
10th-percentile RMSE and 90th-percentile chattering as the spread over the plants.

    python benchmarks/tune_frontier.py --config C [--limits 1.05,1.5,2,none] [--out DIR]

Writes under ``--out``: a run folder a limit (``limit-<value>/``, `hexjax tune`'s),
``frontier.json`` (every tuning's held-out summary and wall seconds) and ``frontier.png``.
"""

import argparse
import json
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from hexjax.config import load_config, with_overlay  # noqa: E402
from hexjax.jobs import tune  # noqa: E402
from hexjax.jobs.tune_plants import CHATTER_MARGIN  # noqa: E402
from hexjax.runtime import cache_compilations  # noqa: E402
from hexjax.viz.plots import save_figure  # noqa: E402


def _limits(text: str) -> list[float | None]:
    return [None if value == "none" else float(value) for value in text.split(",")]


def frontier_figure(rows: list[dict], path: Path) -> None:
    """Median RMSE ratio against median chattering ratio, a point a tuning, with the
    10th-percentile RMSE and 90th-percentile chattering ratios as bars."""
    fig, ax = plt.subplots(figsize=(7, 5), layout="constrained")
    for row in rows:
        rmse, chatter = row["held_out"]["rmse_ratio"], row["held_out"]["chattering_ratio"]
        x, y = chatter["median"], rmse["median"]
        ax.errorbar(
            x,
            y,
            xerr=[[0], [chatter["p90"] - x]],
            yerr=[[y - rmse["p10"]], [0]],
            fmt="o",
            capsize=3,
        )
        label = "no limit (the hinge)" if row["limit"] is None else f"limit {row['limit']:g}"
        ax.annotate(
            f"{label}: {100 * row['held_out']['dominated_fraction']:.0f} % dominated",
            (x, y),
            textcoords="offset points",
            xytext=(6, 4),
            fontsize=8,
        )
    ax.axvline(1 + CHATTER_MARGIN, color="grey", lw=0.8, ls="--")
    ax.axhline(1.0, color="grey", lw=0.8, ls="--")
    left, right = ax.get_xlim()
    bottom, top = ax.get_ylim()
    ax.fill_between(
        [min(left, 1 + CHATTER_MARGIN), 1 + CHATTER_MARGIN],
        1.0,
        top,
        color="tab:green",
        alpha=0.12,
        label="a plant here: the tuning dominates the config's parameters",
    )
    ax.set_xlim(min(left, 0.9), right)
    ax.set_ylim(bottom, top)
    ax.legend(loc="lower right", fontsize=8)
    ax.set_xlabel("chattering after / before, median (bar to the 90th percentile)")
    ax.set_ylabel("worst-axis RMSE before / after, median (bar to the 10th percentile)")
    ax.set_title(f"Held-out plants ({rows[0]['held_out']['plants']}): the tuning's trade-off")
    save_figure(fig, path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, required=True)
    parser.add_argument("--limits", type=_limits, default=_limits("1.05,1.5,2,none"))
    parser.add_argument("--out", type=Path, default=Path("runs/tune-frontier"))
    args = parser.parse_args()
    cache_compilations()
    base = load_config(args.config)
    if base.tune.distribution is None or not base.tune.distribution.held_out_scenarios:
        parser.error(f"{args.config}: tune.distribution needs held_out_scenarios > 0")
    rows = []
    for limit in args.limits:
        out = args.out / f"limit-{'none' if limit is None else f'{limit:g}'}"
        out.mkdir(parents=True, exist_ok=True)
        config = with_overlay(base, {"tune": {"chattering_limit": limit}})
        started = time.perf_counter()
        summary = tune.run(config, out)
        rows.append(
            {
                "limit": limit,
                "held_out": summary["held_out_plants"],
                "wall_s": time.perf_counter() - started,
            }
        )
        held = summary["held_out_plants"]
        print(
            f"limit {limit}: RMSE ratio median {held['rmse_ratio']['median']:.3f} "
            f"(10th pct. {held['rmse_ratio']['p10']:.3f}), chattering ratio median "
            f"{held['chattering_ratio']['median']:.3f} (90th pct. "
            f"{held['chattering_ratio']['p90']:.3f}), dominated "
            f"{100 * held['dominated_fraction']:.0f} %, {rows[-1]['wall_s']:.0f} s",
            flush=True,
        )
        (args.out / "frontier.json").write_text(json.dumps(rows, indent=1) + "\n")
    frontier_figure(rows, args.out / "frontier.png")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
