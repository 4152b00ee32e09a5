"""`hexjax bench precision`: the planner's objectives and violations of random candidates and
the tracking errors of two of the thesis's closed-loop cases, in this process's float type,
compared with those of another run (float32 against float64: two processes).
"""

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from hexjax.config import Config, case_on, convert
from hexjax.control import closed_loop
from hexjax.errors import InputError
from hexjax.jobs import simulate as simulate_job
from hexjax.jobs.bench import header
from hexjax.jobs.plan_outputs import AXES
from hexjax.planning import candidate, trajectory
from hexjax.planning.trajectory import OBJECTIVE_NAMES
from hexjax.runtime import measure

__all__ = ["PRECISION_ARRAYS", "TOLERANCE", "TRACKING_CASES", "precision"]

TOLERANCE = 1e-3  # float32 is offered where it agrees with float64 this closely (relative)
PRECISION_ARRAYS = "precision.npz"
# Closed loops of the precision benchmark: the thesis's case 1 without and with disturbance
# (one vmapped program: cases that change only the plant and the scenario).
TRACKING_CASES = ("case1", "case1-dist")


def precision(
    config: Config,
    candidates: int,
    out: Path,
    *,
    reference: Path | None = None,
    seed: int = 0,
    repeats: int = 3,
) -> dict:
    """The planner's objectives and violations of ``candidates`` random candidates, and the
    tracking RMSE per axis of `TRACKING_CASES` on the config, in this process's float type; the
    arrays go to ``out/precision.npz``. With ``reference`` (the folder of such a run in
    another float type, e.g. float64), their relative differences from it
    (`hexjax.runtime.measure.relative_difference`; of a case, over its six axes' RMSE) and whether
    each is within `TOLERANCE`.

    The two types run in two processes: JAX's float type is fixed per process here
    (``--dtype``), so that every constant of a program takes it.

    Raises:
      InputError: ``reference`` holds no such arrays, or of other candidates.
    """
    spec, dt = config.planner, config.simulation.time_step
    model, limits = convert.model(config), convert.motion_limits(config)
    start, end = (jnp.asarray(p.array()) for p in (spec.start, spec.target))
    lower, upper = trajectory.decision_bounds(spec.increment, spec.interval)
    rng = np.random.default_rng(seed)
    decisions = rng.uniform(np.asarray(lower), np.asarray(upper), (candidates, len(lower)))

    def objectives(decisions):
        one = lambda d: candidate.evaluate(model, limits, start, end, spec.n_samples, d)
        return jax.vmap(one)(decisions)

    cases = [case_on(config, simulate_job.case_path(name))[0] for name in TRACKING_CASES]
    for name, case in zip(TRACKING_CASES, cases, strict=True):
        if (
            case.control != config.control
            or case.simulation.reference != config.simulation.reference
        ):
            raise InputError(f"case {name}: another controller or path than the config's")
    stack = lambda trees: jax.tree.map(lambda *leaves: jnp.stack(leaves), *trees)
    plants = stack([convert.plant_model(case) for case in cases])
    scenarios = stack([convert.scenario(case) for case in cases])
    controller, params = convert.controller(config), convert.controller_params(config.control)
    desired = simulate_job.build_reference(config)

    def tracking(plants, scenarios):
        def one(plant, scenario):
            rollout = closed_loop.closed_loop(
                closed_loop.analytic_plant(plant),
                controller,
                params,
                desired,
                scenario,
                jax.random.key(seed),
                dt,
            )
            error = rollout.trace.pose - desired.pose
            return jnp.sqrt(jnp.mean(error**2, axis=0)), rollout.diverged

        return jax.vmap(one)(plants, scenarios)

    planner, (f, cv) = measure.measure(objectives, jnp.asarray(decisions), repeats=repeats)
    loop, (rmse, diverged) = measure.measure(tracking, plants, scenarios, repeats=repeats)
    arrays = dict(decisions=decisions, f=np.asarray(f), cv=np.asarray(cv), rmse=np.asarray(rmse))
    np.savez(Path(out) / PRECISION_ARRAYS, **arrays)
    steps = desired.t.shape[0]
    summary = header("precision", candidates=candidates, samples=spec.n_samples) | {
        "programs": {
            f"objectives of {candidates} candidates": planner.summary(
                candidates * spec.n_samples, "sample"
            ),
            f"{len(cases)} closed loops": loop.summary(len(cases) * steps, "step", None),
        },
        "diverged": dict(zip(TRACKING_CASES, np.asarray(diverged).tolist(), strict=True)),
        "rmse": {
            name: dict(zip(AXES, row, strict=True))
            for name, row in zip(TRACKING_CASES, np.asarray(rmse).tolist(), strict=True)
        },
    }
    if reference is not None:
        summary |= _compare(arrays, Path(reference))
    return summary


def _compare(arrays: dict, reference: Path) -> dict:
    """Relative differences of this run's arrays from those of the run in ``reference``."""
    try:
        with np.load(reference / PRECISION_ARRAYS) as saved:
            base = {name: saved[name] for name in arrays}
    except (OSError, KeyError) as err:
        raise InputError(
            f"--reference {reference}: no {PRECISION_ARRAYS} of `hexjax bench precision` "
            f"there ({err})"
        ) from None
    if base["decisions"].shape != arrays["decisions"].shape or not np.allclose(
        base["decisions"], arrays["decisions"], rtol=1e-6
    ):
        raise InputError(
            f"--reference {reference}: other candidates; run both with the same "
            "--candidates, --seed and --config"
        )
    difference = {
        "plan": {
            name: measure.relative_difference(arrays["f"][:, i], base["f"][:, i])
            for i, name in enumerate(OBJECTIVE_NAMES)
        }
        | {"constraint_violation": measure.relative_difference(arrays["cv"], base["cv"])},
        "tracking_rmse": {
            name: measure.relative_difference(arrays["rmse"][i], base["rmse"][i])
            for i, name in enumerate(TRACKING_CASES)
        },
    }
    within = {
        name: bool(value <= TOLERANCE)
        for part in difference.values()
        for name, value in part.items()
    }
    return {
        "reference": str(reference),
        "tolerance": TOLERANCE,
        "relative_difference": difference,
        "feasible_agreement": float(np.mean((arrays["cv"] <= 0) == (base["cv"] <= 0))),
        "within_tolerance": within,
    }
