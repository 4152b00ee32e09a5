"""Tuning over a distribution of plants: the drawn training scenarios and the held-out check.

With a `tune.distribution` section, `hexjax tune` trains on `training_scenarios` plants drawn
from its ranges (`hexjax.control.plant_distribution`) beside the `tune.training` cases, and
judges the tuned parameters on `held_out_scenarios` plants drawn from another key plus the
ranges' corners, on multi-sine paths the tuning never ran: before (the config's parameters)
and after, as `hexjax simulate` would run them (the config's switching) for `tune.duration`.
Per plant, the RMSE ratio is the worst-axis RMSE before over after (above 1: the tuned track
better) and the chattering ratio after over before (at most 1 + `CHATTER_MARGIN`: the tuned
chatter no more than that); the tuned parameters dominate on a plant where both hold
(`held_out_plants.csv` has every plant's draws and figures). With `tune.rates_ablation`, a
second tuning with α1, α2 held is judged beside the first on the
held-out plants whose plant changes during the run (`rates_ablation_table`).
"""

import jax
import jax.numpy as jnp
import numpy as np

from hexjax.config import Config, convert, with_overlay
from hexjax.control import closed_loop, controllers, tracking
from hexjax.control import plant_distribution as distribution
from hexjax.control import tuning as tune
from hexjax.jobs import simulate as simulate_job
from hexjax.mechanism.motion import Motion

__all__ = [
    "CHATTER_MARGIN",
    "held_out_plants",
    "held_out_table",
    "plant_batch",
    "rates_ablation_table",
]

CHATTER_MARGIN = 0.05  # the chattering ratio a dominating tuning may reach, 1.05×


def _dominated(rmse_ratio: np.ndarray, chatter_ratio: np.ndarray) -> np.ndarray:
    """(S,) where the tuned parameters dominate: they track better and chatter at most
    1 + `CHATTER_MARGIN` times as much."""
    return (rmse_ratio > 1) & (chatter_ratio <= 1 + CHATTER_MARGIN)


def _paths(config: Config, seeds: tuple[int, ...]) -> Motion:
    """The multi-sine paths of ``seeds``, `tune.duration` long, stacked (K, N, …)."""
    motions = []
    for seed in seeds:
        overlay = {"reference": "multisine", "multisine_seed": seed}
        case = with_overlay(config, {"simulation": overlay | {"duration_s": config.tune.duration}})
        motions.append(simulate_job.build_reference(case))
    return jax.tree.map(lambda *leaves: jnp.stack(leaves), *motions)


def _path_of(seeds: tuple[int, ...], total: int) -> np.ndarray:
    """(total,) the index into ``seeds`` of each plant's path: plant i runs path i modulo
    their number."""
    return np.arange(total) % len(seeds)


def plant_batch(config: Config, held_out: bool, first_key: int) -> tuple[tune.Batch, np.ndarray]:
    """The drawn plants of `tune.distribution` as a `tune.Batch`, and their `Mismatch` draws.

    Training: `training_scenarios` draws of key `seed` on `training_paths`. Held out:
    `held_out_scenarios` draws of key `seed + 1` and the ranges' corners, on `held_out_paths`.
    Plant i's path is the seeds' i-th modulo their number, its sensor noise drawn from PRNG
    key ``first_key + i``.

    Args:
      config: a config with a `tune.distribution` section.
      held_out: which of the two sets.
      first_key: the seed of plant 0's sensor noise.

    Returns:
      (the batch, (S, F) the draws' values, SI, in `Mismatch._fields` order).
    """
    spec = config.tune.distribution
    ranges = convert.mismatch_ranges(spec)
    key = jax.random.PRNGKey(spec.seed + int(held_out))
    count = spec.held_out_scenarios if held_out else spec.training_scenarios
    draws = distribution.sample(key, ranges, count, spec.changing_fraction)
    if held_out:
        draws = jax.tree.map(
            lambda a, b: jnp.concatenate([a, b]), draws, distribution.corners(ranges)
        )
    total = draws.platform_mass_scale.shape[0]
    nominal, base = convert.model(config), convert.scenario(config)
    plants, scenarios = distribution.plants(nominal, base, draws, config.tune.duration)
    seeds = spec.held_out_paths if held_out else spec.training_paths
    paths = _paths(config, seeds)
    which = _path_of(seeds, total)
    desired = jax.tree.map(lambda leaf: leaf[which], paths)
    keys = jax.vmap(jax.random.PRNGKey)(first_key + jnp.arange(total))
    return tune.Batch(plants, scenarios, desired, keys), np.stack(draws, axis=1)


def _judge(config: Config):
    """``judge(params, batch)`` -> (S,) worst-axis RMSE (mm or deg), chattering (N·m/s) and
    diverged of every plant of a batch under ASMC params; one program for every params."""
    controller = convert.controller(config)
    dt = config.simulation.time_step

    def one(params, plant, scenario, desired, key):
        rollout = closed_loop.closed_loop(
            closed_loop.analytic_plant(plant), controller, params, desired, scenario, key, dt
        )
        figures = tracking.figures(rollout, desired, dt)
        return jnp.max(figures.rmse), figures.chattering, figures.diverged

    return jax.jit(lambda params, batch: jax.vmap(one, (None, 0, 0, 0, 0))(params, *batch))


def _ratios(before: tuple, after: tuple) -> tuple[dict, np.ndarray]:
    """The summary of `held_out_plants` of two judgements (`_judge`'s) of the same plants, and
    (S, 2) every plant's RMSE and chattering ratios."""
    rmse_before, chatter_before, diverged_before = before
    rmse_after, chatter_after, diverged_after = after
    rmse_ratio = np.asarray(rmse_before / rmse_after)
    chatter_ratio = np.asarray(chatter_after / chatter_before)
    dominates = _dominated(rmse_ratio, chatter_ratio)
    summary = {
        "plants": int(rmse_ratio.size),
        "rmse_ratio": {
            "median": float(np.median(rmse_ratio)),
            "p10": float(np.percentile(rmse_ratio, 10)),
            "worst": float(np.min(rmse_ratio)),
        },
        "chattering_ratio": {
            "median": float(np.median(chatter_ratio)),
            "p90": float(np.percentile(chatter_ratio, 90)),
            "worst": float(np.max(chatter_ratio)),
        },
        "dominated_fraction": float(np.mean(dominates)),
        "diverged_before": int(np.sum(diverged_before)),
        "diverged_after": int(np.sum(diverged_after)),
    }
    return summary, np.stack([rmse_ratio, chatter_ratio], axis=1)


def _plant_table(
    config: Config, draws: np.ndarray, before: tuple, after: tuple, ratios: np.ndarray
) -> dict[str, np.ndarray]:
    """Every held-out plant as a row: its index, path, whether it is a corner of the ranges,
    its draws (in the config's display units, keyed as `tune.distribution` writes them), its
    worst-axis RMSE and chattering before and after, their ratios and whether it is dominated.

    Args:
      config: a config with a `tune.distribution` section.
      draws: (S, F) the plants' draws, SI, in `Mismatch._fields` order (`plant_batch`'s).
      before, after: `_judge`'s (RMSE, chattering, diverged) of the plants.
      ratios: (S, 2) `_ratios`'s RMSE and chattering ratios.

    Returns:
      column name -> (S,) values.
    """
    spec = config.tune.distribution
    total = draws.shape[0]
    table = {
        "plant": np.arange(total),
        "multisine_seed": np.asarray(spec.held_out_paths)[_path_of(spec.held_out_paths, total)],
        "corner": np.arange(total) >= spec.held_out_scenarios,
    }
    for name, column in zip(distribution.Mismatch._fields, draws.T, strict=True):
        key, factor = spec.display_key(name)
        table[key] = column / factor
    for when, (rmse, chatter, diverged) in (("before", before), ("after", after)):
        table[f"worst_axis_rmse_{when}"] = np.asarray(rmse)
        table[f"chattering_{when}"] = np.asarray(chatter)
        table[f"diverged_{when}"] = np.asarray(diverged)
    rmse_ratio, chatter_ratio = ratios.T
    table |= {
        "rmse_ratio": rmse_ratio,
        "chattering_ratio": chatter_ratio,
        "dominated": _dominated(rmse_ratio, chatter_ratio),
    }
    return table


def held_out_plants(
    config: Config,
    tuned: controllers.ASMCParams,
    first_key: int,
    rates_held: controllers.ASMCParams | None = None,
) -> tuple[dict, dict[str, np.ndarray]]:
    """The config's parameters against the tuned ones on the held-out plants (module docstring).

    Args:
      config: a config with a `tune.distribution` section (its `control` is "before").
      tuned: the tuned ASMC params.
      first_key: the seed of the first held-out plant's sensor noise.
      rates_held: the params of a tuning with α1, α2 held (`tune.rates_ablation`); None: none.

    Returns:
      (the summary: plants, the ratios' median, 10th percentile and worst, the fraction
      dominated, diverged counts; with ``rates_held``, under ``rates_ablation`` the same of the
      two tunings on the plants that change during the run; every plant's row, `_plant_table`).
    """
    batch, draws = plant_batch(config, held_out=True, first_key=first_key)
    judge = _judge(config)
    before = judge(convert.controller_params(config.control), batch)
    after = judge(tuned, batch)
    summary, ratios = _ratios(before, after)
    table = _plant_table(config, draws, before, after, ratios)
    if rates_held is not None:
        shift = np.stack(batch.scenario.plant_change.shift)  # (3, S)
        changing = np.any(shift != 0, axis=0)
        on_changing = lambda judged: tuple(np.asarray(x)[changing] for x in judged)
        held = judge(rates_held, batch)
        summary["rates_ablation"] = {
            "rates tuned": _ratios(on_changing(before), on_changing(after))[0],
            "rates held": _ratios(on_changing(before), on_changing(held))[0],
        }
    return summary, table


def held_out_table(summary: dict) -> str:
    """The held-out plants' section of `report.md`."""
    rmse, chatter = summary["rmse_ratio"], summary["chattering_ratio"]
    return "\n".join(
        [
            f"# Tuned against the config's parameters, on {summary['plants']} held-out plants",
            "",
            "Drawn from `tune.distribution` with another key, plus its corners, on multi-sine "
            "paths the tuning never ran (`held_out_plants.png`).",
            "",
            "| ratio | median | 10th percentile | worst |",
            "|---|---|---|---|",
            f"| worst-axis RMSE, before / after | {rmse['median']:.3g}× | {rmse['p10']:.3g}× "
            f"| {rmse['worst']:.3g}× |",
            f"| chattering, after / before | {chatter['median']:.3g}× | "
            f"{chatter['p90']:.3g}× (90th) | {chatter['worst']:.3g}× |",
            "",
            f"The tuned parameters dominate (track better, chatter at most "
            f"{1 + CHATTER_MARGIN:g}× as much) on {100 * summary['dominated_fraction']:.0f} % of "
            f"the plants; runs diverged: {summary['diverged_before']} before, "
            f"{summary['diverged_after']} after.",
            "",
        ]
    )


def rates_ablation_table(ablation: dict) -> str:
    """`report.md`'s section of `tune.rates_ablation`: the tuning with α1, α2 tuned and with
    them held, on the held-out plants that change during the run (each row a `held_out_plants`
    summary of those plants, with its ``kp_rate``, ``kd_rate`` and training ``loss``)."""
    lines = [
        f"# What tuning the adaptive rates buys: {ablation['rates tuned']['plants']} held-out "
        "plants that change during the run",
        "",
        "The same training batch tuned twice, α1 and α2 tuned with the others and held at the "
        "config's values; ratios against the config's parameters on the held-out plants whose "
        "payload or friction changes mid-path (`tune.rates_ablation`).",
        "",
        "| tuning | α1, α2 | training loss | RMSE before / after: median, worst | "
        "chattering after / before: median, worst | dominated |",
        "|---|---|---|---|---|---|",
    ]
    for name, row in ablation.items():
        rmse, chatter = row["rmse_ratio"], row["chattering_ratio"]
        lines.append(
            f"| {name} | {row['kp_rate']:.4g}, {row['kd_rate']:.4g} | {row['loss']:.4g} | "
            f"{rmse['median']:.4g}×, {rmse['worst']:.4g}× | "
            f"{chatter['median']:.4g}×, {chatter['worst']:.4g}× | "
            f"{100 * row['dominated_fraction']:.0f} % |"
        )
    return "\n".join(lines) + "\n"
