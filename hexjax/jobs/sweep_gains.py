"""The gain-grid sweep: a grid of controller parameters, one sharded batch of runs.

`hexjax sweep gains --param kp_rate=0.01:1:32:log --param kd_rate=0.001:0.1:32:log` runs the
closed loop of a config (or of a case on it) once per grid cell, the cell's values set in the
controller's params — traced data, so the whole grid shares one compiled program — and the
chunk's cells laid out over the devices (`hexjax.runtime.sharding`), each device's cells as
the lanes of one batch (`hexjax.control.batched_loop`). It writes the run directory:

- ``gains.csv``: one row a cell (the first parameter slowest), one column per ``--param`` as
  typed (values in the unit its name carries), then ``worst_rmse_mm`` and ``max_error_mm``
  (worst of x, y, z), ``chattering`` (N·m/s), ``max_abs_torque_Nm`` and ``diverged``; a
  diverged run's figures cover its steps before divergence (`hexjax.control.tracking.figures`);
- ``gains.png``: heat maps of RMSE and chattering over the first two parameters (a line plot
  for one), diverged cells hatched, the config's point ("thesis") and the ``--tuned`` one
  marked; a figure constant up to round-off over the grid (on the nominal path the gains
  may not matter) is drawn in one colour and titled "flat", and ``summary.json``'s ``flat``
  names it with its value;
- ``sweep.json`` (the definition) and ``chunks/`` (`hexjax.jobs.sweep.run_chunks`).
"""

import functools
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hexjax.config import Config, ControlSpec, convert, with_overlay
from hexjax.control import batched_loop, controllers, tracking
from hexjax.errors import ConfigError, InputError
from hexjax.files import saved
from hexjax.files.yaml_loader import read_yaml
from hexjax.jobs import simulate as simulate_job
from hexjax.jobs import sweep
from hexjax.moo.indicators import flat_value
from hexjax.runtime import sharding
from hexjax.viz import sweep_plots

__all__ = ["COLUMNS", "GainAxis", "gain_axes", "read_tuned", "run", "with_values"]

COLUMNS = ("worst_rmse_mm", "max_error_mm", "chattering", "max_abs_torque_Nm", "diverged")
# The columns gains.png maps, and their panels' titles.
MAPPED = {"worst_rmse_mm": "worst RMSE x, y, z [mm]", "chattering": "chattering [N·m/s]"}
CSV = "gains.csv"
# The fields of its `sweep.json` (`run`'s definition) and their checks (`sweep.read_definition`).
DEFINITION_FIELDS = {
    "params": lambda v: sweep.texts(v) and bool(v),
    "tuned": lambda v: v is None or isinstance(v, str),
    "seed": sweep.whole,
    "chunk": lambda v: sweep.whole(v, least=1),
}


class GainAxis(NamedTuple):
    """A swept controller parameter.

    Attributes:
      axis: name as typed and values in its unit.
      field: the `ControlSpec` field (and params leaf) it sets.
      factor: SI value per unit of the typed name.
    """

    axis: sweep.Axis
    field: str
    factor: float


def _params_fields(params: Any) -> dict[str, tuple[str, ...]]:
    """Leaf name -> its path of attribute names in a controller's params (NamedTuples)."""
    fields = {}
    for name, value in params._asdict().items():
        if hasattr(value, "_asdict"):
            fields |= {leaf: (name, *path) for leaf, path in _params_fields(value).items()}
        else:
            fields[name] = (name,)
    return fields


def gain_axes(config: Config, axes: list[sweep.Axis]) -> list[GainAxis]:
    """The swept parameters of the config's controller, their ends checked as config values.

    Raises:
      InputError: a name that is no parameter of the controller, or written without a unit
        its field needs, or a grid too large (`sweep.check_grid`); ConfigError: an end
        outside the field's allowed range (named).
    """
    params = convert.controller_params(config.control)
    known = _params_fields(params)
    out = []
    for axis in axes:
        try:
            field, factor = ControlSpec._split_unit_key(axis.name)
        except ValueError as err:
            raise InputError(f"--param {axis.name}: {err}") from None
        if field not in known:
            raise InputError(
                f"--param {axis.name}: not a parameter of the {config.control.controller} "
                f"controller; one of {', '.join(known)} (with a unit where it has one)"
            )
        for end in (axis.values[0], axis.values[-1]):
            with_overlay(config, {"control": {axis.name: end}})
        out.append(GainAxis(axis, field, 1.0 if factor is None else factor))
    if len({a.field for a in out}) < len(out):
        raise InputError("--param: each parameter once")
    sweep.check_grid(axes)
    return out


def with_values(params: Any, paths: tuple[tuple[str, ...], ...], values: jax.Array) -> Any:
    """``params`` with the leaf at each path set to ``values[i]`` (SI), on every joint."""
    for path, value in zip(paths, values, strict=True):
        params = _replace(params, path, value)
    return params


def _replace(params: Any, path: tuple[str, ...], value: jax.Array) -> Any:
    head, *rest = path
    leaf = getattr(params, head)
    new = _replace(leaf, tuple(rest), value) if rest else jnp.broadcast_to(value, leaf.shape)
    return params._replace(**{head: new})


@functools.partial(jax.jit, static_argnames=("paths", "grid", "static"))
def _chunk_figures(values, args, *, paths, grid, static):
    """`tracking.Figures` of every cell ``values (C, n)`` (SI), C a multiple of the devices."""
    plant, nominal, params, desired, scenario, key = args

    static = dict(static)
    dt = static["dt"]

    def block(values, plant, nominal, params, desired, scenario, key):
        cells = jax.vmap(lambda v: with_values(params, paths, v))(values)
        kind, switching = static["controller_kind"], static["switching"]
        controller = controllers.make_controller(nominal, kind, switching)
        runs = batched_loop.closed_loops(plant, controller, cells, desired, scenario, key, dt)
        return tracking.figures(runs, desired, dt)

    mapped = sharding.map_blocks(block, grid, n_batched=1)
    return mapped(values, plant, nominal, params, desired, scenario, key)


def _point(config: Config, gains: list[GainAxis]) -> list[float] | None:
    """The config's value of each swept parameter in its typed unit; None if per joint."""
    point = []
    for gain in gains:
        value = np.asarray(getattr(config.control, gain.field), float)
        if not np.all(value == value.flat[0]):
            return None
        point.append(float(value.flat[0]) / gain.factor)
    return point


def read_tuned(path: str | None, config: Config) -> Config | None:
    """`config` with the ``--tuned`` file's parameters (a ``tuned.yaml``: only a ``control:``
    section), or None without one.

    Raises:
      ConfigError: the file is missing, unreadable, holds more than a ``control:`` section, or
        a value the config refuses (the file named).
    """
    if path is None:
        return None
    tuned = read_yaml(path, "tuned parameters")
    if not isinstance(tuned, dict) or set(tuned) - {"control"}:
        raise ConfigError(f"{path}: expected only a `control:` section")
    try:
        return with_overlay(config, tuned)
    except ConfigError as err:
        raise ConfigError(f"tuned parameters {path}: {err}") from None


def flat_figures(figures: dict[str, np.ndarray]) -> dict[str, float]:
    """The figures (of `COLUMNS`, but ``diverged``) constant up to round-off over the grid,
    each with its value (`hexjax.moo.indicators.flat_value`): the grid varies them only in
    their last digits, not as structure."""
    values = {name: flat_value(figures[name]) for name in COLUMNS[:-1]}
    return {name: value for name, value in values.items() if value is not None}


def _rows(values: np.ndarray, figures: dict[str, np.ndarray]) -> list[list]:
    return [
        [*cell, *(figures[name][i] for name in COLUMNS)] for i, cell in enumerate(values.tolist())
    ]


def check(config: Config, definition: dict) -> tuple[list[GainAxis], Config | None, np.ndarray]:
    """What `run` refuses, checked before any cell is computed (and, from the command line,
    before a run folder is made): the plant, the ``--param`` axes, the ``--tuned`` file, the
    grid's size, the reference and the memory of a chunk of closed loops side by side.

    Returns:
      ``(gains, tuned, values)``: the swept parameters, the config with the ``--tuned`` file's
      values (or None) and the grid's cells, (n_cells, n_params) in their typed units.

    Raises:
      InputError: see `run`.
    """
    if config.simulation.plant.kind != "analytic":
        raise InputError("sweep gains: the grid runs on the analytic plant (simulation.plant)")
    gains = gain_axes(config, [sweep.parse_axis(t, "--param") for t in definition["params"]])
    tuned = read_tuned(definition.get("tuned"), config)
    values = sweep.grid_values([g.axis for g in gains])
    simulate_job.check_reference(config, runs=min(definition["chunk"], len(values)))
    return gains, tuned, values


def run(
    config: Config,
    out: Path,
    definition: dict,
    *,
    progress: Callable[[int, int], None] | None = None,
    notice: Callable[[str], None] | None = None,
) -> dict:
    """Runs (or resumes) the gain grid of ``definition`` and writes the run directory.

    Args:
      config: the validated config of the runs (a case already applied).
      out: the run directory.
      definition: ``params`` (the ``--param`` texts), ``tuned`` (a ``tuned.yaml`` or None),
        ``seed`` (sensor noise) and ``chunk`` (cells per chunk), as `sweep.json` holds it.
      progress: called as ``progress(chunks_done, n_chunks)``.
      notice: as `hexjax.jobs.sweep.run_chunks`'s: a saved chunk that is computed again.

    Returns:
      The summary (``summary.json``).

    Raises:
      InputError: not the analytic plant, a bad ``--param`` or ``--tuned`` file, a missing
        reference, too many steps for the memory (`check`): before any cell is computed.
    """
    gains, tuned, values = check(config, definition)
    factors = np.array([g.factor for g in gains])
    args, static = simulate_job.rollout_inputs(config, definition["seed"])
    paths = tuple(_params_fields(args[2])[g.field] for g in gains)
    grid = sharding.mesh()
    chunk = sharding.padded_length(definition["chunk"], grid.size)
    replicated = sharding.put(args, grid, batched=False)
    names = [g.axis.name for g in gains]

    def compute(indices):
        cells = sharding.pad(values[indices] * factors, chunk)
        figures = _chunk_figures(
            sharding.put(cells, grid),
            replicated,
            paths=paths,
            grid=grid,
            static=tuple(static.items()),
        )
        figures = jax.tree.map(lambda a: a[: len(indices)], sharding.fetch(figures))
        return {
            "worst_rmse_mm": np.max(figures.rmse[:, :3], axis=1),
            "max_error_mm": np.max(figures.max_error[:, :3], axis=1),
            "chattering": figures.chattering,
            "max_abs_torque_Nm": figures.max_abs_torque,
            "diverged": figures.diverged,
        }

    def write(rows):
        n = len(rows["diverged"])
        sweep.write_csv(out / CSV, [*names, *COLUMNS], _rows(values[:n], rows))

    mark = saved.fingerprint("sweep gains", config, definition=definition)
    figures = sweep.run_chunks(
        out, len(values), chunk, compute, mark, on_rows=write, progress=progress, notice=notice
    )
    marks = {"thesis": _point(config, gains)}
    if tuned is not None:
        marks["tuned"] = _point(tuned, gains)
    marks = {label: point for label, point in marks.items() if point is not None}
    flat = flat_figures(figures)
    if len(gains) <= 2:
        sweep_plots.gain_maps(
            [g.axis.values for g in gains],
            names,
            [g.axis.log for g in gains],
            {title: figures[name] for name, title in MAPPED.items()},
            figures["diverged"],
            marks,
            out / "gains.png",
            flat={MAPPED[name]: value for name, value in flat.items() if name in MAPPED},
        )
    best = int(np.argmin(np.where(figures["diverged"], np.inf, figures["worst_rmse_mm"])))
    return {
        "cells": len(values),
        "diverged": int(np.sum(figures["diverged"])),
        "best": dict(zip([*names, *COLUMNS], _rows(values, figures)[best], strict=True)),
        "marks": marks,
        "flat": flat,
        "devices": grid.size,
        "chunk": chunk,
    }
