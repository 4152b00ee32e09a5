"""How far the ASMC's adaptive gains move in a run, on a steady plant and on one that changes.

The config's controller (Table 5-4's α1, α2 in `configs/thesis.yaml`) along the config's path
for `--duration` s on the analytic plant, steady and with a payload of `--payload` kg picked up
halfway (the servos' friction rising by `--viscous` and `--coulomb` at the same time): the
largest crank error and the largest change of K_p(t) and K_d(t) from their initial values
(Eq. 4-37/4-38). What the adaptive rates can buy is bounded by how far they move the gains.

    PYTHONPATH=. python benchmarks/adaptive_gain_drift.py [--config configs/thesis.yaml]
        [--duration 2] [--payload 1.2] [--viscous 0.05] [--coulomb 0.1]
"""

import argparse

import jax
import jax.numpy as jnp
import numpy as np

jax.config.update("jax_enable_x64", True)

from hexjax.config import load_config, with_overlay  # noqa: E402
from hexjax.control.plant_change import PlantChange, PlantShift  # noqa: E402
from hexjax.control.rollout import rollout  # noqa: E402
from hexjax.jobs import simulate as simulate_job  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/thesis.yaml")
    parser.add_argument("--duration", type=float, default=2.0, help="s")
    parser.add_argument("--payload", type=float, default=1.2, help="kg picked up halfway")
    parser.add_argument("--viscous", type=float, default=0.05, help="N·m·s/rad gained")
    parser.add_argument("--coulomb", type=float, default=0.1, help="N·m gained")
    args = parser.parse_args()
    config = load_config(args.config)
    config = with_overlay(config, {"simulation": {"duration_s": args.duration}})
    inputs, static = simulate_job.rollout_inputs(config, unroll_stages=False)
    plant, nominal, params, desired, scenario, key = inputs
    shift = PlantShift(*map(jnp.asarray, (args.payload, args.viscous, args.coulomb)))
    change = PlantChange(jnp.asarray(args.duration / 2), jnp.asarray(0.0), shift)
    print(f"{args.config}: kp_rate {config.control.kp_rate:g}, kd_rate {config.control.kd_rate:g}")
    for name, run_scenario in (
        ("steady", scenario),
        ("changing", scenario._replace(plant_change=change)),
    ):
        run = rollout(plant, nominal, params, desired, run_scenario, key, **static)
        trace = jax.tree.map(np.asarray, run.trace)
        error = np.max(np.abs(np.asarray(desired.q) - trace.q))
        kp, kd = (np.max(np.abs(gain - gain[0])) for gain in (trace.kp, trace.kd))
        print(
            f"{name:>9}: max |q_e| {error:.3g} rad, max |K_p(t) − K_p(0)| {kp:.3g} N·m/rad "
            f"(K_p(0) {trace.kp[0, 0]:g}), max |K_d(t) − K_d(0)| {kd:.3g} N·m·s/rad "
            f"(K_d(0) {trace.kd[0, 0]:g})"
        )


if __name__ == "__main__":
    main()
