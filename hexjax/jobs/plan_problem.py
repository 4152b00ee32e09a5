"""The planning problem of a config (SPEC §4–§5): what `hexjax.jobs.plan` and
`hexjax.jobs.sweep_plan` plan.

`with_overrides` sets the command line's choices in a config's planner section;
`planning_problem` builds the config's `hexjax.planning.Planning` from the pytrees and the
`hexjax.planning.PlannerSettings` of the one conversion (`hexjax.config.convert`).
"""

import functools

from hexjax.config import Config, convert, with_overlay
from hexjax.errors import UnreachablePoseError
from hexjax.planning import Planning, make_planning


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
      UnreachablePoseError: a leg cannot reach the start or the target pose (named:
        ``planner.target: …``).
    """
    spec = config.planner
    model, limits = convert.model(config), convert.motion_limits(config)
    settings = convert.planner_settings(spec)
    try:
        return make_planning(model, limits, spec.start.array(), spec.target.array(), settings)
    except UnreachablePoseError as err:
        raise UnreachablePoseError(f"planner.{err}") from None
