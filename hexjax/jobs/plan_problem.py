"""The planning problem of a config (SPEC §4–§5): what `hexjax.jobs.plan` searches.

`planning_problem` builds it from ``config.planner`` (the search's problem at the config's
fidelity and the full-fidelity one, with the model, limits and end poses they take as data);
`programs` calls its compiled programs through the `hexjax.runtime.program_cache`.
"""

import functools
from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hexjax.config import Config, convert, with_overlay
from hexjax.errors import UnreachablePoseError
from hexjax.mechanism.dynamics import Model
from hexjax.mechanism.kinematics import check_reachable
from hexjax.moo import mopso
from hexjax.planning import trajectory
from hexjax.planning.trajectory import MotionLimits
from hexjax.runtime import program_cache


class Planning(NamedTuple):
    """A config's planning problem and what it is built from."""

    problem: mopso.Problem  # the search's, at the config's fidelity
    exact: mopso.Problem  # at full fidelity (``n_samples``); ``problem`` when that is full
    model: Model
    limits: MotionLimits
    start: np.ndarray  # (6,) P_0, SI
    end: np.ndarray  # (6,) P_e, SI
    key: str  # digest of what its programs depend on besides their arguments (program_cache)


def with_overrides(
    config: Config,
    *,
    target_mm_deg=None,
    n_particles: int | None = None,
    n_iterations: int | None = None,
    polish: bool | None = None,
    search_dtype: str | None = None,
) -> Config:
    """``config`` with another target pose (mm, deg), budget, polish or search float type in
    its planner section.

    Raises:
      ConfigError: naming the planner field and its allowed range (e.g. ``n_particles``).
    """
    fields = dict(
        n_particles=n_particles, n_iterations=n_iterations, polish=polish, search_dtype=search_dtype
    )
    updates = {name: value for name, value in fields.items() if value is not None}
    if target_mm_deg is not None:
        keys = ("x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg")
        updates["target"] = dict(zip(keys, target_mm_deg, strict=True))
    return with_overlay(config, {"planner": updates} if updates else {})


@functools.lru_cache(maxsize=8)
def planning_problem(config: Config) -> Planning:
    """The planning problem of ``config.planner`` (cached: one compilation per config).

    The swarm is dealt out over every device of JAX's default backend: on a CPU, one per
    core after `hexjax.runtime.xla_cpu.one_device_per_core`, as `hexjax plan` calls it.

    Raises:
      UnreachablePoseError: a leg cannot reach the start or the target pose (named).
    """
    spec = config.planner
    model = convert.model(config)
    start, end = spec.start.array(), spec.target.array()
    for name, pose in (("start", start), ("target", end)):
        try:
            check_reachable(model.geometry, pose)
        except UnreachablePoseError as err:
            raise UnreachablePoseError(f"planner.{name}: {err}") from None
    limits = convert.motion_limits(config)
    lower, upper = trajectory.decision_bounds(spec.increment, spec.interval)
    args = (model, limits, jnp.asarray(start), jnp.asarray(end), spec.n_samples, lower, upper)
    n_devices = jax.device_count()
    nodes = spec.quadrature_nodes if spec.fidelity == "low" else None
    exact = trajectory.problem(*args, batch_size=_evaluation_batch(spec, None), n_devices=n_devices)
    problem = exact
    if nodes is not None:
        batch_size = _evaluation_batch(spec, nodes)
        problem = trajectory.problem(
            *args, batch_size=batch_size, n_devices=n_devices, quadrature_nodes=nodes
        )
    # The model, limits and poses are the problems' data (arguments), not constants: one
    # compiled program serves every problem of these sizes, whatever its target or model.
    batches = (exact.batch_size, problem.batch_size, n_devices)
    key = program_cache.digest(spec.n_samples, lower, upper, batches, nodes)
    return Planning(problem, exact, model, limits, start, end, key)


def _chosen_or_default(chosen, on_cpu, otherwise):
    """A planner setting: ``chosen`` where the config sets it, else the default for JAX's
    backend."""
    return chosen or (on_cpu if jax.default_backend() == "cpu" else otherwise)


def _evaluation_batch(spec, quadrature_nodes: int | None) -> int | None:
    """Candidates evaluated together at full fidelity (``quadrature_nodes`` None) or by
    quadrature: the planner section ``spec``'s ``evaluation_batch``, or its default (on a
    CPU 1 at full fidelity and 4 by quadrature, on a GPU the whole swarm)."""
    return _chosen_or_default(spec.evaluation_batch, 1 if quadrature_nodes is None else 4, None)


def batch_problems(spec) -> int:
    """Problems a batched MOPSO program holds: the planner section ``spec``'s
    ``batch_problems``, or its default (1 on a CPU, 8 on a GPU)."""
    return _chosen_or_default(spec.batch_problems, 1, 8)


def polish_batch(spec) -> int | None:
    """Members a device polishes together: the planner section ``spec``'s ``polish_batch``,
    or its default (25 on a CPU; on a GPU None, each device's whole share at once)."""
    return _chosen_or_default(spec.polish_batch, 25, None)


# The planning problem's evaluation of a fixed-size block of rows (`mopso.evaluate`), jitted
# once for every program that runs it.
evaluate_rows = jax.jit(mopso.evaluate)


def programs(planning: Planning) -> Callable:
    """``call(name, fn, *args) -> fn(*args)`` for ``planning``'s programs: through the
    `hexjax.runtime.program_cache` where it serves (`hexjax.runtime.program_cache.default`), else
    directly (``fn`` jitted)."""
    cache = program_cache.default()
    if cache is None:
        return lambda name, fn, *args: fn(*args)
    return lambda name, fn, *args: cache(program_cache.digest(planning.key, name), fn, *args)
