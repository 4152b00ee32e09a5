"""The tune job: gradient tuning of the ASMC on the config's training cases (`control.tuning`).

`training_batch` turns the `tune.training` cases into one vmapped `hexjax.control.tuning.Batch`
(each case applied to the config, lasting `tune.duration`, on the analytic plant); `run` optimises,
checkpoints every `tune.checkpoint_every` steps (`checkpoint.npz`: θ, the optimiser state,
the loss history, with the fingerprint of the run's config and steps, `hexjax.files.saved`) and
writes the run directory:

- `tuned.yaml`: a `control:` section with the tuned values, for
  `hexjax simulate --controller-params DIR/tuned.yaml`;
- `loss.png`: the loss, total and per training scenario, at the start and after each step
  (the last point the tuned parameters');
- `report.md` and `summary.json`: before / after on the held-out cases (`tune.held_out`, each
  as its case file says: its path, plant, switching), worst-axis RMSE, max error,
  chattering, max |τ|, diverged; `summary.json` also the loss at the tuned parameters
  (`loss`) and `loss_history`, the total of `loss.png`; with `tune.distribution`, the
  held-out plants (`hexjax.jobs.tune_plants`), and with `tune.rates_ablation` a second tuning
  of the same batch with α1, α2 held at the config's values, both judged on the held-out plants
  that change during the run.
"""

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import yaml

from hexjax.config import Config, ControlSpec, TuneSpec, case_on, convert, with_overlay
from hexjax.control import controllers
from hexjax.control import tuning as tune
from hexjax.control.plant_distribution import N_CORNERS
from hexjax.errors import ConfigError, InputError
from hexjax.files import saved
from hexjax.files.json_file import write_json
from hexjax.jobs import simulate as simulate_job
from hexjax.jobs import tune_plants
from hexjax.jobs.sweep import write_csv
from hexjax.viz import plots, robustness

__all__ = [
    "CHECKPOINT",
    "Tuning",
    "cases",
    "check_sizes",
    "held_out_table",
    "noise_seeds",
    "optimizer",
    "run",
    "training_batch",
    "tuned_overlay",
]

CHECKPOINT = saved.CHECKPOINT


class Tuning(NamedTuple):
    """A config's tuning problem.

    Attributes:
      titles: the training cases' titles.
      batch: the training scenarios, stacked (`tune.Batch`, leading axis S).
      base: the controller params of the config (the start, and the untuned ones).
      theta: the initial log-parameters.
      loss_of: (θ, reference `tune.Metrics`) -> (loss, (per-scenario losses, metrics)).
      evaluate: θ -> the training scenarios' `tune.Metrics` (jitted; `tune.start` measures
        the reference of a tuning without it).
    """

    titles: list[str]
    batch: tune.Batch
    base: controllers.ASMCParams
    theta: jax.Array
    loss_of: Callable
    evaluate: Callable


def _cases(config: Config, field: str) -> list[tuple[Config, str]]:
    """The cases `config.tune.<field>` names, each applied to `config`, with their titles.

    Raises:
      ConfigError: a case that cannot be read or is invalid on the config (field and name).
    """
    cases = []
    for name in getattr(config.tune, field):
        try:
            cases.append(case_on(config, simulate_job.case_path(name)))
        except ConfigError as err:
            raise ConfigError(f"tune.{field}: case {name!r}: {err}") from None
    return cases


def _training_cases(config: Config) -> list[tuple[Config, str]]:
    """`_cases` of `tune.training`, each checked to be on the analytic plant."""
    training = _cases(config, "training")
    for name, (case, _) in zip(config.tune.training, training, strict=True):
        if case.simulation.plant.kind != "analytic":
            raise ConfigError(f"tune.training: case {name!r} must run on the analytic plant")
    return training


def cases(config: Config) -> tuple[list[tuple[Config, str]], list[tuple[Config, str]]]:
    """The `tune.training` and the `tune.held_out` cases applied to a config, with their
    titles: every name resolved and checked, so that a bad one fails before a tuning starts.

    Raises:
      ConfigError: a case that cannot be read or is invalid on the config, or a training case
        that is not on the analytic plant.
    """
    return _training_cases(config), _cases(config, "held_out")


def _training_case(case: Config, config: Config) -> Config:
    """A training case as the tuning runs it: lasting `tune.duration`."""
    return with_overlay(case, {"simulation": {"duration_s": config.tune.duration}})


def check_sizes(config: Config) -> None:
    """Every case's steps and memory (`hexjax.jobs.simulate.check_reference`), before any
    work: the training cases side by side, each as long as the others (they are stacked),
    the held-out ones each alone.

    Raises:
      ConfigError: see `cases`; a case of too few steps or too many for the memory, a
        training case whose CSV reference outlasts `tune.duration_s` (named), or training
        steps that the reverse gradient's `tune.checkpoint_chunk` does not divide.
    """
    training, held_out = cases(config)
    spec = config.tune
    drawn = spec.distribution.training_scenarios if spec.distribution is not None else 0
    for name, (case, _) in zip(spec.training, training, strict=True):
        case = _training_case(case, config)
        try:
            steps = simulate_job.check_reference(case, runs=len(training) + drawn)
        except InputError as err:
            raise ConfigError(f"tune.training: case {name!r}: {err}") from None
        if steps != simulate_job.check_steps(case):
            raise ConfigError(
                f"tune.training: case {name!r}: its reference outlasts tune.duration_s = "
                f"{config.tune.duration:g}; the training cases run side by side, equally long: "
                "a longer tune.duration_s, or a shorter reference"
            )
        if spec.gradient == "reverse" and steps % spec.checkpoint_chunk:
            raise ConfigError(
                f"tune.checkpoint_chunk = {spec.checkpoint_chunk} does not divide the {steps} "
                f"training steps (tune.duration_s = {spec.duration:g} at time_step_s = "
                f"{config.simulation.time_step:g}); the reverse gradient rematerialises whole "
                "chunks: a checkpoint_chunk that divides them, or another duration_s"
            )
    for name, (case, _) in zip(spec.held_out, held_out, strict=True):
        try:
            simulate_job.check_reference(case)
        except InputError as err:
            raise ConfigError(f"tune.held_out: case {name!r}: {err}") from None


def training_batch(config: Config, seed: int = 0) -> tuple[tune.Batch, list[str]]:
    """The `tune.training` cases of a config as one `tune.Batch`, and their titles; case i's
    sensor noise drawn from seed ``seed + i``. With `tune.distribution`, its drawn training
    plants follow the C cases (`tune_plants.plant_batch`, plant j's noise from ``seed + C + j``).

    Raises:
      ConfigError: see `cases`.
      UnreachablePoseError: a case's path out of reach.
    """
    spec, parts, titles = config.tune, [], []
    for index, (case, title) in enumerate(_training_cases(config)):
        case = _training_case(case, config)
        desired = simulate_job.build_reference(case)
        key = jax.random.PRNGKey(seed + index)
        parts.append((convert.plant_model(case), convert.scenario(case), desired, key))
        titles.append(title)
    stacked = tune.Batch(*jax.tree.map(lambda *leaves: jnp.stack(leaves), *parts))
    if spec.distribution is not None and spec.distribution.training_scenarios > 0:
        drawn, _ = tune_plants.plant_batch(config, held_out=False, first_key=seed + len(parts))
        stacked = jax.tree.map(lambda a, b: jnp.concatenate([a, b]), stacked, drawn)
        titles += [f"drawn plant {i}" for i in range(spec.distribution.training_scenarios)]
    return stacked, titles


def problem(config: Config, seed: int = 0) -> Tuning:
    """The tuning problem of a config: its training batch (`training_batch` of ``seed``), loss
    and starting point.

    Raises:
      ConfigError: the controller is not the ASMC (only its parameters are tuned).
    """
    if config.control.controller != "asmc":
        raise ConfigError(
            f"control.controller = {config.control.controller!r}: `hexjax tune` tunes asmc"
        )
    spec, dt = config.tune, config.simulation.time_step
    batch, titles = training_batch(config, seed)
    base = convert.controller_params(config.control)
    controller = controllers.make_controller(convert.model(config), "asmc", "tanh")
    weights = convert.tuning_weights(config)
    chunk = spec.checkpoint_chunk if spec.gradient == "reverse" else None
    theta = tune.from_params(base, spec.per_joint)
    evaluate = jax.jit(lambda th: tune.evaluate(th, base, batch, controller, weights, dt))

    tail = math.ceil(spec.tail_fraction * len(titles))
    held = convert.tuning_constraint(config)

    def loss_of(th, initial, multipliers=None):
        return tune.loss(
            th, base, batch, initial, controller, weights, dt, chunk, tail, held, multipliers
        )

    return Tuning(titles, batch, base, theta, loss_of, evaluate)


def optimizer(spec: TuneSpec, steps: int, fixed: tuple[str, ...] | None = None):
    """`tune.optimizer` of a config's `tune` section for ``steps`` steps (the first
    ⌊`warmup_fraction` · steps⌋ of them the rate's warmup), the parameters ``fixed`` held
    (default the section's)."""
    fixed = spec.fixed if fixed is None else fixed
    warmup = math.floor(spec.warmup_fraction * steps)
    settings = (spec.learning_rate, steps, spec.clip_norm, fixed, warmup, spec.momentum)
    return tune.optimizer(*settings, spec.epsilon)


def noise_seeds(config: Config) -> int:
    """How many consecutive seeds from ``--seed`` a tuning's sensor noises take: one a
    training case and drawn plant, and one a held-out case or held-out plant after those."""
    spec, drawn = config.tune, config.tune.distribution
    training = len(spec.training) + (drawn.training_scenarios if drawn else 0)
    held_plants = 0
    if drawn is not None and drawn.held_out_scenarios > 0:  # the draws and the corners
        held_plants = drawn.held_out_scenarios + N_CORNERS
    return max(training + held_plants, len(spec.held_out))


def tuned_overlay(config: Config, params: controllers.ASMCParams) -> dict:
    """A `control:` overlay with the tuned values of `params`, YAML keys with their units."""
    values = {}
    for term, name in tune.TUNED:
        value = np.asarray(getattr(getattr(params, term), name))
        values[name] = float(value[0]) if np.all(value == value[0]) else value.tolist()
    spec = config.control.model_copy(update=values)
    written = spec.to_yaml_dict()
    keys = [_yaml_key(ControlSpec, name) for _, name in tune.TUNED]
    return {"control": {key: written[key] for key in keys}}


def _yaml_key(section, name: str) -> str:
    """The key under which `Section.to_yaml_dict` writes field `name` (its display unit)."""
    return section.display_key(name)[0]


def _checkpoint(state: tune.TuneState, history: list[list[float]]) -> dict[str, np.ndarray]:
    """The arrays of a checkpoint: the state's leaves (``leaf0`` …) and the loss history."""
    leaves = {f"leaf{i}": np.asarray(x) for i, x in enumerate(jax.tree.leaves(state))}
    return {"history": np.asarray(history), **leaves}


def _restored(
    arrays: dict[str, np.ndarray], like: tune.TuneState, path: Path
) -> tuple[tune.TuneState, list[list[float]]]:
    """`_checkpoint`'s state (laid out as ``like``) and loss history.

    Raises:
      SavedFileError: the checkpoint ``path``'s state is not laid out as ``like`` (another
        version of the tuner wrote it).
    """
    expected = jax.tree.leaves(like)
    saved_leaves = sorted(name for name in arrays if name.startswith("leaf"))
    shapes = [arrays.get(f"leaf{i}", np.empty(0)).shape for i in range(len(expected))]
    if len(saved_leaves) != len(expected) or shapes != [np.shape(x) for x in expected]:
        raise saved.SavedFileError(
            f"{path}: its tuner state ({len(saved_leaves)} arrays) is not this version's "
            f"({len(expected)} arrays): start again without --resume, or in another --out"
        )
    leaves = [jnp.asarray(arrays[f"leaf{i}"]) for i in range(len(expected))]
    return jax.tree.unflatten(jax.tree.structure(like), leaves), arrays["history"].tolist()


def _losses(info: dict) -> list[float]:
    """A row of the loss history from a step's `info`: the total loss, then each training
    scenario's, at the θ the step started from."""
    return [float(info["loss"]), *np.asarray(info["losses"]).tolist()]


def run(
    config: Config,
    out: Path,
    *,
    steps: int | None = None,
    resume: bool = False,
    seed: int = 0,
    progress: Callable[[int, int, float, float], None] | None = None,
) -> dict:
    """Tune, checkpoint, evaluate on the held-out cases and write the run directory.

    Args:
      config: the validated config (its `control` is the start, `tune` the settings).
      out: existing run directory.
      steps: optimiser steps (default `tune.steps`).
      resume: continue from `out/checkpoint.npz` (from the start if there is none).
      seed: of the sensor noise: training case i's and held-out case i's is ``seed + i``.
      progress: called as `progress(done, total, loss, grad_norm)` after each step: ``total``
        the steps of every tuning (twice ``steps`` with `tune.rates_ablation`).

    Returns:
      the summary (what `summary.json` holds).

    Raises:
      SavedFileError: with ``resume``, a checkpoint that is damaged or another run's
        (`hexjax.files.saved.load`), before any computation.
    """
    started, spec = time.perf_counter(), config.tune
    steps = spec.steps if steps is None else steps
    mark = saved.fingerprint("tune", config, steps=steps, seed=seed)
    arrays = saved.load(out / CHECKPOINT, mark) if resume and (out / CHECKPOINT).exists() else None
    _, held_out = cases(config)  # every case checked before the tuning
    tuning = problem(config, seed)
    opt = optimizer(spec, steps)
    step = tune.make_step(tuning.loss_of, opt, spec.gradient, convert.tuning_constraint(config))
    if arrays is not None:
        unit = tune.unit_metrics(len(tuning.titles), tuning.theta.dtype)
        state, history = _restored(arrays, tune.init(tuning.theta, opt, unit), out / CHECKPOINT)
    else:
        state, history = tune.start(step, tuning.theta, opt, len(tuning.titles)), []
    total = 2 * steps if spec.rates_ablation else steps  # the steps `progress` counts

    def after_step(state, history, info):
        done = int(state.step)
        if done % spec.checkpoint_every == 0 or done == steps:
            saved.save(out / CHECKPOINT, _checkpoint(state, history), mark)
        if progress is not None:
            progress(done, total, float(info["loss"]), float(info["grad_norm"]))

    state, losses = _optimise(step, state, history, steps, after_step)
    tuned = tune.to_params(state.best, tuning.base)
    overlay = tuned_overlay(config, tuned)
    (out / "tuned.yaml").write_text(yaml.safe_dump(overlay, sort_keys=False))
    plots.tuning_loss(losses, tuning.titles, out / "loss.png")
    rows = [
        _held_out(name, case, title, overlay, seed=seed + index)
        for index, (name, (case, title)) in enumerate(zip(spec.held_out, held_out, strict=True))
    ]
    ablation = _rates_held(config, tuning, steps, progress) if spec.rates_ablation else None
    plants = None
    if spec.distribution is not None and spec.distribution.held_out_scenarios > 0:
        first_key = seed + len(tuning.titles)
        held = None if ablation is None else ablation[0]
        plants, table = tune_plants.held_out_plants(config, tuned, first_key, held)
        write_csv(out / "held_out_plants.csv", list(table), zip(*table.values(), strict=True))
        ratios = np.stack([table["rmse_ratio"], table["chattering_ratio"]], axis=1)
        robustness.ratio_scatter(ratios, tune_plants.CHATTER_MARGIN, out / "held_out_plants.png")
    sections = [held_out_table(rows)] if rows else []
    if plants is not None:
        sections.append(tune_plants.held_out_table(plants))
    if ablation is not None:
        rates = {"rates tuned": (tuned, float(state.best_loss)), "rates held": ablation}
        for name, (params, loss) in rates.items():
            plants["rates_ablation"][name] |= _rates(params) | {"loss": loss}
        sections.append(tune_plants.rates_ablation_table(plants["rates_ablation"]))
    summary = {
        "steps": steps,
        "gradient": spec.gradient,
        "loss": float(state.best_loss),
        "loss_history": losses[:, 0].tolist(),
        "training": tuning.titles,
        "tuned": overlay["control"],
        "held_out": rows,
        "held_out_plants": plants,
        "wall_s": time.perf_counter() - started,
    }
    write_json(out / "summary.json", summary)
    (out / "report.md").write_text("\n".join(sections) or "No held-out cases or plants.\n")
    return summary


def _optimise(
    step: Callable, state: tune.TuneState, history: list, steps: int, after_step: Callable
) -> tuple[tune.TuneState, np.ndarray]:
    """`step` from ``state`` until ``steps`` are taken, `after_step(state, history, info)`
    after each: the final state, its ``best`` the tuned θ, and the loss history (`_losses`
    rows) with the loss at the last θ last. A step's info holds the loss at the θ it starts
    from; that of the last θ is one more call of the step, which counts it in ``best`` (its
    update unused; so no other program compiles)."""
    while int(state.step) < steps:
        state, info = step(state)
        history.append(_losses(info))
        after_step(state, history, info)
    state, info = step(state)
    return state, np.asarray([*history, _losses(info)])


def _rates_held(
    config: Config, tuning: Tuning, steps: int, progress: Callable | None
) -> tuple[controllers.ASMCParams, float]:
    """`tune.rates_ablation`: the same tuning with α1 and α2 held at the config's values too
    (from the start, not checkpointed): its params and its loss at them."""
    spec = config.tune
    fixed = tuple(dict.fromkeys((*spec.fixed, "kp_rate", "kd_rate")))
    opt = optimizer(spec, steps, fixed)
    step = tune.make_step(tuning.loss_of, opt, spec.gradient, convert.tuning_constraint(config))

    def after_step(state, history, info):
        if progress is not None:
            loss, grad_norm = float(info["loss"]), float(info["grad_norm"])
            progress(steps + int(state.step), 2 * steps, loss, grad_norm)

    start = tune.start(step, tuning.theta, opt, len(tuning.titles))
    state, _ = _optimise(step, start, [], steps, after_step)
    return tune.to_params(state.best, tuning.base), float(state.best_loss)


def _rates(params: controllers.ASMCParams) -> dict[str, float]:
    """α1 and α2 of ASMC params (their mean over the joints), as the config's `kp_rate` and
    `kd_rate`."""
    return {name: float(np.mean(getattr(params.adaptive, name))) for name in ("kp_rate", "kd_rate")}


_REPORTED = ("worst_rmse", "worst_max_error", "chattering", "max_abs_torque_Nm", "diverged")


def _figures(summary: dict) -> dict:
    return {
        "worst_rmse": max(summary["rmse"].values()),
        "worst_max_error": max(summary["max_error"].values()),
        "chattering": summary["chattering"],
        "max_abs_torque_Nm": summary["max_abs_torque_Nm"],
        "diverged": summary["diverged"],
    }


def _held_out(name: str, case: Config, title: str, overlay: dict, seed: int) -> dict:
    """Before / after figures of one held-out case (`case`, the config with it applied), as
    `hexjax simulate` runs it."""
    before = simulate_job.run_config(case, seed).summary
    after = simulate_job.run_config(with_overlay(case, overlay), seed).summary
    return {"case": name, "title": title, "before": _figures(before), "after": _figures(after)}


def held_out_table(rows: list[dict]) -> str:
    """`report.md`: a before / after table of the held-out cases (mm or deg, N·m/s, N·m)."""
    head = ["case", *(f"{k} before / after" for k in _REPORTED), "RMSE ratio"]
    lines = ["# Tuned against the thesis's parameters, on held-out cases", ""]
    lines += ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    for row in rows:
        cells = [f"{row['title']} (`{row['case']}`)"]
        for key in _REPORTED:
            b, a = row["before"][key], row["after"][key]
            cells.append(f"{b} / {a}" if isinstance(b, bool) else f"{b:.4g} / {a:.4g}")
        cells.append(f"{row['before']['worst_rmse'] / row['after']['worst_rmse']:.2f}×")
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Worst-axis figures over x, y, z (mm) and roll, pitch, yaw (deg)."]
    return "\n".join(lines) + "\n"
