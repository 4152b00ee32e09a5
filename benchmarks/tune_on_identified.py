"""`hexjax tune` on the identified model against tuning on the true plant, both deployed on the
true plant (issue 36's target: the identified tuning's RMSE within 1.2× the true one's).

Every stage as a user runs it (`hexjax.cli.main`, in-process, a run folder a stage in --out):

1. `record/`: `hexjax simulate --case CASE` — the plant the fit is not told (`CASE`'s
   `simulation.plant`; by default `configs/cases/identify/train.yaml`: 20 s of multi-sine 3 on
   the analytic plant, 13-bit encoders with noise);
2. `identify/`: `hexjax identify record/trajectory.csv --config C`, its `identify:` section as
   it is: `identified.yaml`;
3. `tune-nominal/`, `tune-identified/`, `tune-true/`: `hexjax tune` with the same reduced
   `tune:` section (`--steps`, `--tune-duration`, forward mode, no drawn plants; training on
   the multi-sines `--training-paths` under `CASE`'s sensors) on C, on `identified.yaml`, and on
   the config an exact fit would write (`hexjax.jobs.identify.simulated_parameters`: the true
   plant as the model, so that it differs from the identified one by the fit's errors alone);
4. deployment: each tuning's parameters with the model of the config it was tuned on (C's for
   the thesis's parameters and the nominal tuning) on the true plant, under `CASE`'s sensors,
   along paths no stage ran (`--held-out-paths`, `--deploy-duration` s each): worst-axis RMSE
   and chattering, and the ratio (identified-tuned RMSE) / (true-tuned RMSE), means over paths.

    PYTHONPATH=. python benchmarks/tune_on_identified.py [--config configs/thesis.yaml]
        [--case configs/cases/identify/train.yaml] [--steps 40] [--tune-duration 2]
        [--training-paths 0,1] [--held-out-paths thesis,5,6] [--deploy-duration 5]
        [--out runs/tune-on-identified]

Writes under ``--out`` the run folders, `cases/` (the training cases), `configs/` (the three
tuned configs), ``tune_on_identified.json`` (the fit against the truth, the tuned parameters,
every deployment's figures, the ratio, each stage's wall seconds) and ``deployed.png``.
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
import numpy as np  # noqa: E402
import yaml  # noqa: E402

from hexjax import cli  # noqa: E402
from hexjax.config import Config, case_on, convert, load_config, with_overlay  # noqa: E402
from hexjax.control.rollout import rollout  # noqa: E402
from hexjax.jobs import identify as identify_job  # noqa: E402
from hexjax.jobs import simulate as simulate_job  # noqa: E402
from hexjax.jobs.simulate_report import summarize  # noqa: E402
from hexjax.viz.plots import save_figure  # noqa: E402

TARGET = 1.2  # issue 36: identified-tuned RMSE ≤ 1.2 × true-tuned, on the true plant


def _paths(text: str) -> list[str]:
    return text.split(",")


def path_overlay(path: str) -> dict:
    """The `simulation:` keys of a path: "thesis" (Chapter 5.2's) or a multi-sine's seed."""
    if path == "thesis":
        return {"reference": "thesis"}
    return {"reference": "multisine", "multisine_seed": int(path)}


def conditions(case: Config) -> dict:
    """A case's `simulation:` section less its plant, as YAML keys: the sensors, disturbance,
    step and path the controller runs under, whatever plant a config gives it."""
    return {k: v for k, v in case.simulation.to_yaml_dict().items() if k != "plant"}


def write_training_cases(case: Config, paths: list[str], folder: Path) -> list[str]:
    """A case file a training path (`case`'s conditions on it), in `folder`: their paths."""
    folder.mkdir(parents=True, exist_ok=True)
    files = []
    for path in paths:
        file = folder / f"train-{path}.yaml"
        simulation = conditions(case) | path_overlay(path)
        title = f"tune_on_identified: training path {path}"
        file.write_text(yaml.safe_dump({"title": title, "simulation": simulation}))
        files.append(str(file.resolve()))
    return files


def exact_config(base: Config, case: Config) -> Config:
    """`base` with the overlay an exact identification of `case`'s plant would write."""
    truth = identify_job.simulated_parameters(case)
    return with_overlay(base, identify_job.identified_overlay(base, truth))


def simulated_plant(config: Config) -> dict:
    """What a config simulates of the plant a fit sees: plate mass (payload in), servo friction
    (mean of the six), lag, bias and the encoders' offsets, in the report's units."""
    model, scenario = convert.plant_model(config), convert.scenario(config)
    return {
        "plate_mass_kg": float(model.platform_mass),
        "viscous_friction_N_m_s_rad": float(np.mean(model.viscous_friction)),
        "coulomb_friction_N_m": float(np.mean(model.coulomb_friction)),
        "torque_lag_ms": 1e3 * float(scenario.torque_lag),
        "torque_bias_N_m": float(np.mean(scenario.torque_bias)),
        "encoder_offset_deg": np.degrees(scenario.encoder_offset).tolist(),
    }


def fitted_against_truth(identified: Config, case: Config) -> dict:
    """`simulated_plant` of the identified config beside the true plant's, with the relative
    error of each scalar."""
    fitted, true = simulated_plant(identified), simulated_plant(case)
    out = {}
    for name, value in fitted.items():
        out[name] = {"identified": value, "true": true[name]}
        if np.ndim(value) == 0:
            out[name]["relative_error"] = (value - true[name]) / true[name] if true[name] else None
    return out


def deployed(controller: Config, plant: Config, seed: int) -> dict:
    """`controller`'s model and parameters on `plant`'s plant, sensors and path
    (`hexjax.jobs.simulate.rollout_inputs` of each): the run's figures (`summarize`)."""
    (plant_data, _, _, desired, scenario, key), static = simulate_job.rollout_inputs(
        plant, seed, unroll_stages=False
    )
    spec = controller.control
    static |= {"controller_kind": spec.controller, "switching": spec.switching}
    nominal, params = convert.model(controller), convert.controller_params(spec)
    run = rollout(plant_data, nominal, params, desired, scenario, key, **static)
    desired, run = jax.tree.map(np.asarray, (desired, run))
    return summarize(desired, run, plant.simulation.time_step)


def figures(summary: dict) -> dict:
    """The deployment figures reported: worst-axis RMSE (mm or deg), chattering (N·m/s)."""
    return {
        "worst_rmse": max(summary["rmse"].values()),
        "chattering": summary["chattering"],
        "max_abs_torque_Nm": summary["max_abs_torque_Nm"],
        "diverged": summary["diverged"],
    }


def cli_stage(argv: list[str], out: Path) -> float:
    """`hexjax <argv> --out <out> --force` in this process: its wall seconds.

    Raises:
      SystemExit: the command did not exit 0.
    """
    started = time.perf_counter()
    status = cli.main([*argv, "--out", str(out), "--force"])
    if status != 0:
        raise SystemExit(f"hexjax {' '.join(argv)}: exit status {status}")
    return time.perf_counter() - started


def deployment_figure(table: dict[str, dict[str, dict]], path: Path) -> None:
    """Worst-axis RMSE and chattering on each held-out path, a bar a parameter set (a run that
    diverged marked: its figures are over the steps before)."""
    names, paths = list(table), list(next(iter(table.values())))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.4), layout="constrained")
    width = 0.8 / len(names)
    for ax, key, label in (
        (axes[0], "worst_rmse", "worst-axis RMSE (mm or deg)"),
        (axes[1], "chattering", "chattering (N·m/s)"),
    ):
        for i, name in enumerate(names):
            rows = [table[name][p] for p in paths]
            x = np.arange(len(paths)) + i * width
            ax.bar(x, [row[key] for row in rows], width, label=name, color=f"C{i}")
            for xx, row in zip(x, rows, strict=True):
                if row["diverged"]:
                    ax.annotate("diverged", (xx, row[key]), ha="center", va="bottom", fontsize=7)
        ax.set_xticks(np.arange(len(paths)) + 0.4 - width / 2, [f"path {p}" for p in paths])
        ax.set_ylabel(label)
    axes[0].set_yscale("log")
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", ncols=len(names))
    fig.suptitle("Deployed on the true plant, along held-out paths")
    save_figure(fig, path)


def path_name(case: Config) -> str:
    """The name `path_overlay` gives a case's path (a CSV reference: its file)."""
    sim = case.simulation
    return str(sim.multisine_seed) if sim.reference == "multisine" else sim.reference


def tune_overlay(steps: int, duration: float, training: list[str]) -> dict:
    """The reduced `tune:` section every tuning shares: `steps` forward-mode steps of
    `duration` s on the training cases alone (no drawn plants, no held-out cases: the
    deployment judges)."""
    return {
        "tune": {
            "steps": steps,
            "duration_s": duration,
            "gradient": "forward",
            "training": training,
            "held_out": [],
            "distribution": None,
            "rates_ablation": False,
        }
    }


def tune_each(configs: dict[str, Config], overlay: dict, out: Path, seed: int):
    """`hexjax tune` on each config with `overlay` (written to `out/configs/<name>.yaml`),
    into `out/tune-<name>/`: each tuning's `tuned.yaml` overlay and wall seconds."""
    (out / "configs").mkdir(exist_ok=True)
    tuned, wall = {}, {}
    for name, config in configs.items():
        path = out / "configs" / f"{name}.yaml"
        with_overlay(config, overlay).dump(path)
        run = out / f"tune-{name}"
        wall[f"tune-{name}"] = cli_stage(["tune", "--config", str(path), "--seed", str(seed)], run)
        tuned[name] = yaml.safe_load((run / "tuned.yaml").read_text())
    return tuned, wall


def deployment_table(controllers: dict[str, Config], case: Config, paths, duration, seed):
    """Each controller on `case`'s plant and sensors along each path for `duration` s (path
    i's sensor noise from seed + i, alike for every controller): {name: {path: figures}}."""
    table = {name: {} for name in controllers}
    for index, path in enumerate(paths):
        overlay = {"duration_s": duration} | path_overlay(path)
        plant = with_overlay(case, {"simulation": overlay})
        for name, controller in controllers.items():
            table[name][path] = figures(deployed(controller, plant, seed + index))
    return table


def means(table: dict[str, dict[str, dict]]) -> dict[str, dict[str, float]]:
    """Each controller's worst-axis RMSE and chattering, means over the paths."""
    keys = ("worst_rmse", "chattering")
    return {
        name: {key: float(np.mean([row[key] for row in rows.values()])) for key in keys}
        for name, rows in table.items()
    }


def record_and_identify(config: Path, case: Path, out: Path, seed: int) -> dict[str, float]:
    """`hexjax simulate --case` into `out/record/`, then `hexjax identify` of its recording into
    `out/identify/`: each stage's wall seconds."""
    record = ["simulate", "--case", str(case), "--config", str(config), "--seed", str(seed)]
    wall = {"record": cli_stage(record, out / "record")}
    recording = str(out / "record" / "trajectory.csv")
    wall["identify"] = cli_stage(["identify", recording, "--config", str(config)], out / "identify")
    return wall


def rmse_ratios(table: dict[str, dict[str, dict]]) -> tuple[float, dict[str, float]]:
    """Identified-tuned over true-tuned worst-axis RMSE: of the means over the paths, and a
    path each."""
    identified, true = table["tuned on identified"], table["tuned on true"]
    mean = lambda rows: np.mean([row["worst_rmse"] for row in rows.values()])
    per_path = {p: identified[p]["worst_rmse"] / true[p]["worst_rmse"] for p in identified}
    return float(mean(identified) / mean(true)), per_path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, default=Path("configs/thesis.yaml"))
    parser.add_argument("--case", type=Path, default=Path("configs/cases/identify/train.yaml"))
    parser.add_argument("--steps", type=int, default=40, help="tune steps")
    parser.add_argument("--tune-duration", type=float, default=2.0, help="s")
    parser.add_argument("--training-paths", type=_paths, default=_paths("0,1"))
    parser.add_argument("--held-out-paths", type=_paths, default=_paths("thesis,5,6"))
    parser.add_argument("--deploy-duration", type=float, default=5.0, help="s")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("runs/tune-on-identified"))
    args = parser.parse_args()
    base = load_config(args.config)
    case, _ = case_on(base, args.case)
    if set(args.held_out_paths) & {*args.training_paths, path_name(case)}:
        parser.error("--held-out-paths must differ from --training-paths and the case's path")
    args.out.mkdir(parents=True, exist_ok=True)
    wall = record_and_identify(args.config, args.case, args.out, args.seed)
    configs = {
        "nominal": base,
        "identified": load_config(args.out / "identify" / "identified.yaml"),
        "true": exact_config(base, case),
    }
    training = write_training_cases(case, args.training_paths, args.out / "cases")
    overlay = tune_overlay(args.steps, args.tune_duration, training)
    tuned, tune_wall = tune_each(configs, overlay, args.out, args.seed)
    controllers = {"thesis parameters": base}
    controllers |= {f"tuned on {n}": with_overlay(c, tuned[n]) for n, c in configs.items()}
    started = time.perf_counter()
    table = deployment_table(
        controllers, case, args.held_out_paths, args.deploy_duration, args.seed
    )
    wall |= tune_wall | {"deploy": time.perf_counter() - started}
    mean, (ratio, per_path) = means(table), rmse_ratios(table)
    settings = ("steps", "tune_duration", "training_paths", "held_out_paths", "deploy_duration")
    fit = fitted_against_truth(configs["identified"], case)
    result = {
        "config": str(args.config),
        "case": str(args.case),
        "recorded_path": path_name(case),
        "settings": {key: getattr(args, key) for key in (*settings, "seed")},
        "fit": fit,
        "tuned": {name: overlay["control"] for name, overlay in tuned.items()},
        "deployed": table,
        "mean_over_paths": mean,
        "rmse_ratio_identified_to_true": ratio,
        "rmse_ratio_per_path": per_path,
        "target": TARGET,
        "target_met": bool(ratio <= TARGET),
        "wall_s": wall,
    }
    (args.out / "tune_on_identified.json").write_text(json.dumps(result, indent=1) + "\n")
    deployment_figure(table, args.out / "deployed.png")
    print(
        "fitted against true: plate mass {:+.2%}, viscous friction {:+.1%}, Coulomb friction "
        "{:+.1%}, servo lag {:+.1%}, bias {:+.1%}".format(
            *(fit[k]["relative_error"] for k in list(fit)[:5])
        )
    )
    for name, row in mean.items():
        print(
            f"{name:>20}: worst-axis RMSE {row['worst_rmse']:.4g}, chattering "
            f"{row['chattering']:.4g} N·m/s (means over paths)"
        )
    paths = ", ".join(f"{p}: {r:.3f}" for p, r in per_path.items())
    print(f"identified-tuned / true-tuned RMSE {ratio:.3f} (target ≤ {TARGET}); per path {paths}")
    print(f"wall: {', '.join(f'{k} {v:.0f} s' for k, v in wall.items())}; wrote {args.out}")


if __name__ == "__main__":
    main()
