"""Gradient tuning against CMA-ES and Bayesian optimisation, on one loss, at a stated budget.

All three tune the same seven log-parameters θ of the ASMC on the same loss and training batch
(`hexjax.jobs.tune.problem` of the config, the hinge on chattering), from the config's
parameters, in one process on one machine:

- **gradient**: `hexjax tune`'s own optimiser and step (adam through the closed loop on the
  config's `tune` schedule, momentum and `tune.gradient` mode), `--steps` steps;
- **CMA-ES** (the `cma` package, pymoo's dependency): population `--population`, each
  generation's losses in one vmapped call, until `--budget` × the gradient's rollouts;
- **TPE** (optuna's Bayesian optimiser, a tree-structured Parzen estimator; `pip install
  optuna`): one trial a loss, to the same budget, θ searched in the config's value ± `--span`
  (natural log units).

A closed-loop rollout is one training scenario run once: a loss costs S of them, a gradient step
S too (its wall time carries the derivative); every wall time includes that method's
compilation. Prints a table — best loss reached, rollouts, wall seconds, the rollouts and
seconds each method needed to reach the best peer's final loss, and the rollouts each needed
to reach the gradient's — and the loss along the segment of θ from the gradient's tuned θ to
the best peer's (`--population` points, CMA-ES's batch program; not counted): a rise above both ends
says that they are minima of different basins. Writes them with the loss curves and each
method's best θ to `--out`.

The gradient's adam settings are the config's `tune` section's, or those given here
(`--learning-rate`, `--warmup-fraction`, `--momentum`, `--epsilon`, each that field of `tune:`).

    python benchmarks/bench_tune_peers.py [--config configs/thesis.yaml] [--steps 20]
        [--budget 5] [--population 8] [--span 2] [--learning-rate R] [--warmup-fraction W]
        [--momentum B1] [--epsilon E] [--out runs/bench-tune-peers]
"""

import argparse
import json
import time
from pathlib import Path
from typing import NamedTuple

import cma
import jax
import jax.numpy as jnp
import numpy as np
import optuna
from rich.console import Console
from rich.table import Table

jax.config.update("jax_enable_x64", True)

from hexjax.config import with_overlay  # noqa: E402
from hexjax.config.schema import load_config  # noqa: E402
from hexjax.control import tuning  # noqa: E402
from hexjax.jobs import tune as tune_job  # noqa: E402
from hexjax.viz import robustness  # noqa: E402


class Search(NamedTuple):
    """One method's search.

    Attributes:
      losses: (E,) every evaluated loss, in order.
      seconds: (E,) the wall seconds from the method's start to each loss known (its
        compilation included; a CMA-ES generation's all at its end).
      theta: (7,) its best θ.
    """

    losses: np.ndarray
    seconds: np.ndarray
    theta: np.ndarray


def gradient(problem, steps: int, spec) -> Search:
    """The loss after each of ``steps`` gradient steps (the start first); θ the tuned one (the
    best evaluated)."""
    opt = tune_job.optimizer(spec, steps)
    step = tuning.make_step(problem.loss_of, opt, spec.gradient)
    started = time.perf_counter()
    state = tuning.start(step, problem.theta, opt, len(problem.titles))
    losses, seconds = [], []
    for _ in range(steps + 1):  # the last call measures the last θ, its update unused
        state, info = step(state)
        losses.append(float(info["loss"]))
        seconds.append(time.perf_counter() - started)
    return Search(np.asarray(losses), np.asarray(seconds), np.asarray(state.best))


def cma_es(loss_batch, theta0: np.ndarray, evaluations: int, population: int, seed: int):
    """CMA-ES from θ0, σ0 = 0.5, a generation's losses in one batch: its `Search`."""
    options = {"popsize": population, "seed": seed + 1, "verbose": -9}
    strategy = cma.CMAEvolutionStrategy(theta0, 0.5, options)
    started, losses, seconds = time.perf_counter(), [], []
    while len(losses) + population <= evaluations:
        candidates = strategy.ask()
        values = np.asarray(loss_batch(jnp.asarray(np.stack(candidates))))
        values = np.where(np.isfinite(values), values, 1e6)
        strategy.tell(candidates, values.tolist())
        losses += values.tolist()
        seconds += [time.perf_counter() - started] * population
    return Search(np.asarray(losses), np.asarray(seconds), np.asarray(strategy.result.xbest))


def tpe(loss_one, theta0: np.ndarray, evaluations: int, span: float, seed: int):
    """optuna's TPE, one loss a trial, the start enqueued first: its `Search`."""
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    names = [name for _, name in tuning.TUNED]
    study = optuna.create_study(sampler=optuna.samplers.TPESampler(seed=seed))
    study.enqueue_trial(dict(zip(names, theta0.tolist(), strict=True)))
    seconds = []

    def objective(trial):
        theta = [
            trial.suggest_float(n, t - span, t + span) for n, t in zip(names, theta0, strict=True)
        ]
        value = float(loss_one(jnp.asarray(theta)))
        seconds.append(time.perf_counter() - started)
        return value if np.isfinite(value) else 1e6

    started = time.perf_counter()
    study.optimize(objective, n_trials=evaluations)
    losses = [trial.value for trial in study.trials]
    best = [study.best_params[n] for n in names]
    return Search(np.asarray(losses), np.asarray(seconds), np.asarray(best))


def segment(loss_batch, start: np.ndarray, end: np.ndarray, points: int) -> np.ndarray:
    """(points,) the loss along the straight segment of θ from ``start`` to ``end`` (7,) each:
    where it rises above both ends, the two lie in different basins."""
    fractions = np.linspace(0.0, 1.0, points)[:, None]
    return np.asarray(loss_batch(jnp.asarray(start + fractions * (end - start))))


def reached(best_so_far: np.ndarray, target: float) -> int | None:
    """The index of the evaluation at which a best-so-far curve (E,) first reaches ``target``
    (None: never)."""
    hits = np.flatnonzero(best_so_far <= target)
    return None if hits.size == 0 else int(hits[0])


def reaching(search: Search, curve: np.ndarray, target: float, scenarios: int) -> dict:
    """The rollouts and wall seconds a search took to first reach ``target`` (None: never)."""
    index = reached(curve, target)
    if index is None:
        return {"rollouts": None, "seconds": None}
    return {"rollouts": (index + 1) * scenarios, "seconds": float(search.seconds[index])}


ADAM_FIELDS = ("learning_rate", "warmup_fraction", "momentum", "epsilon")  # of `tune:`


def cell(reach: dict, seconds: bool) -> str:
    """A table cell of `reaching`'s figures: "never", the rollouts, or the rollouts and s."""
    if reach["rollouts"] is None:
        return "never"
    return f"{reach['rollouts']}, {reach['seconds']:.1f}" if seconds else str(reach["rollouts"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/thesis.yaml")
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--budget", type=float, default=5.0, help="× the gradient's rollouts")
    parser.add_argument("--population", type=int, default=8)
    parser.add_argument("--span", type=float, default=2.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="runs/bench-tune-peers")
    for field in ADAM_FIELDS:
        parser.add_argument(f"--{field.replace('_', '-')}", type=float, help=f"tune.{field}")
    args = parser.parse_args()
    given = {
        field: getattr(args, field) for field in ADAM_FIELDS if getattr(args, field) is not None
    }
    config = with_overlay(load_config(args.config), {"tune": given})
    if config.tune.per_joint or config.tune.chattering_limit is not None:
        raise SystemExit(
            "peers tune shared parameters on the hinge: no per_joint, no chattering_limit"
        )
    problem = tune_job.problem(config, args.seed)
    scenarios = len(problem.titles)
    initial = problem.evaluate(problem.theta)
    one = lambda theta: problem.loss_of(theta, initial)[0]
    loss_one, loss_batch = jax.jit(one), jax.jit(jax.vmap(one))
    theta0 = np.asarray(problem.theta)
    evaluations = int(args.budget * (args.steps + 1))
    runs = {"gradient": gradient(problem, args.steps, config.tune)}
    runs["CMA-ES"] = cma_es(loss_batch, theta0, evaluations, args.population, args.seed)
    runs["TPE"] = tpe(loss_one, theta0, evaluations, args.span, args.seed)
    curves = {name: np.minimum.accumulate(search.losses) for name, search in runs.items()}
    peer = min(("CMA-ES", "TPE"), key=lambda name: curves[name][-1])
    targets = {"best_peer": float(curves[peer][-1]), "gradient": float(curves["gradient"][-1])}
    rows = []
    for name, search in runs.items():
        row = {
            "method": name,
            "best_loss": float(curves[name][-1]),
            "rollouts": search.losses.size * scenarios,
            "wall_s": float(search.seconds[-1]),
        }
        for what, target in targets.items():
            row[f"to_reach_{what}"] = reaching(search, curves[name], target, scenarios)
        rows.append(row)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    adam = {field: getattr(config.tune, field) for field in ADAM_FIELDS}
    summary = {"config": args.config, "adam": adam, "scenarios": scenarios, "steps": args.steps}
    summary["rows"] = rows
    summary["curves"] = {name: curve.tolist() for name, curve in curves.items()}
    summary["best_theta"] = {name: search.theta.tolist() for name, search in runs.items()}
    line = segment(loss_batch, runs["gradient"].theta, runs[peer].theta, args.population)
    summary["segment"] = {"to": peer, "losses": line.tolist()}
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    robustness.loss_against_rollouts(curves, scenarios, out / "loss_against_rollouts.png")
    table = Table(title=f"Tuning the ASMC, {scenarios} training scenarios, one loss")
    best_peer = f"to {peer}'s {targets['best_peer']:.4f}"
    columns = ("method", "best loss", "rollouts", "wall s", f"rollouts, s {best_peer}")
    for column in (*columns, "rollouts to the gradient's"):
        table.add_column(column, justify="left" if column == "method" else "right")
    for row in rows:
        table.add_row(
            row["method"],
            f"{row['best_loss']:.4f}",
            str(row["rollouts"]),
            f"{row['wall_s']:.1f}",
            cell(row["to_reach_best_peer"], seconds=True),
            cell(row["to_reach_gradient"], seconds=False),
        )
    Console().print(table)
    print(
        f"from the gradient's θ ({line[0]:.4f}) to {peer}'s ({line[-1]:.4f}) the loss peaks at "
        f"{line.max():.4f} ({args.population} points)"
    )
    print(f"wrote {out}/summary.json, {out}/loss_against_rollouts.png")


if __name__ == "__main__":
    main()
