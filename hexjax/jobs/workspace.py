"""The workspace job (thesis Chapter 3.1): single-axis bounds, 6-D volume, slices, files.

`run` computes what `hexjax workspace` reports and writes `slices.png` and `summary.json` into
the run directory; the command line prints it.
"""

from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hexjax.config import Config, convert
from hexjax.files.json_file import write_json
from hexjax.mechanism import workspace
from hexjax.viz import plots

__all__ = ["WorkspaceReport", "display", "run"]

ENCLOSING = 1.25  # the Monte-Carlo box and the slices: this × the single-axis bounds


class WorkspaceReport(NamedTuple):
    """What `run` found.

    Attributes:
      scan: the single-axis `workspace.AxisBounds` (SI).
      thesis_box: (6, 2) the config's workspace box, SI.
      home_violations: names of the limits the home pose itself violates, with margins.
      volume: Monte-Carlo `workspace.VolumeEstimate` in the enclosing box.
      in_box: the same in the thesis box.
      summary: what `summary.json` holds.
    """

    scan: workspace.AxisBounds
    thesis_box: np.ndarray
    home_violations: list[str]
    volume: workspace.VolumeEstimate
    in_box: workspace.VolumeEstimate
    summary: dict


def display(values: np.ndarray, axis: int) -> np.ndarray:
    """SI → mm for translations (axes 0–2), deg for rotations (3–5)."""
    return np.asarray(values) * 1e3 if axis < 3 else np.degrees(values)


def _limit_name(index: int) -> str | None:
    return workspace.LIMIT_NAMES[index] if index >= 0 else None


def run(
    config: Config,
    out: Path,
    seed: int,
    n_samples: int,
    progress: Callable[[str], Callable[[int, int], None]] | None = None,
) -> WorkspaceReport:
    """Scan, sample and slice the workspace of a config; write `out/slices.png`, `summary.json`.

    Args:
      config: the validated config.
      out: existing run directory.
      seed: PRNG seed of the Monte-Carlo samples.
      n_samples: Monte-Carlo poses per box.
      progress: `progress(description)` gives the `(done, total)` callback of a long step.
    """
    geom, limits = convert.geometry(config), convert.pose_limits(config)
    home = workspace.pose_margins(geom, limits, jnp.zeros(6))
    failing = [
        f"{name} ({float(v):+.4g})"
        for name, v in zip(workspace.LIMIT_NAMES, home, strict=True)
        if not v > 0
    ]
    scan = workspace.single_axis_bounds(geom, limits)
    thesis_box = config.workspace.bounds()
    key_scan, key_box = jax.random.split(jax.random.PRNGKey(seed))
    track = progress or (lambda description: None)
    volume = workspace.feasible_volume(
        geom,
        limits,
        ENCLOSING * scan.bounds,
        key_scan,
        n_samples,
        progress=track("Monte-Carlo 6-D volume"),
    )
    in_box = workspace.feasible_volume(
        geom, limits, thesis_box, key_box, n_samples, progress=track("thesis box")
    )
    _plot_slices(geom, limits, scan, thesis_box, out / "slices.png")
    summary = _summary(scan, volume, in_box)
    write_json(out / "summary.json", summary)
    return WorkspaceReport(scan, thesis_box, failing, volume, in_box, summary)


def _plot_slices(geom, limits, scan, thesis_box, path: Path) -> None:
    """XY and XZ slices at the home orientation, coloured by the singularity measures."""
    extent = ENCLOSING * np.max(np.abs(scan.bounds[:3]))
    xy = workspace.slice_maps(geom, limits, (0, 1), ((-extent, extent),) * 2)
    z_lo, z_hi = ENCLOSING * scan.bounds[2]
    xz = workspace.slice_maps(geom, limits, (0, 2), ((-extent, extent), (z_lo, z_hi)))
    plots.workspace_slices(
        [
            ("XY at z = 0", "x", "y", xy.u, xy.v, xy.type1, xy.type2),
            ("XZ at y = 0", "x", "z", xz.u, xz.v, xz.type1, xz.type2),
        ],
        path,
        boxes=[thesis_box[[0, 1]], thesis_box[[0, 2]]],
    )


def _summary(scan, volume, in_box) -> dict:
    bounds = {
        f"{axis}_{'mm' if i < 3 else 'deg'}": list(display(scan.bounds[i], i))
        for i, axis in enumerate(workspace.AXES)
    }
    return {
        "bounds": bounds,
        "limited_by": {
            axis: [_limit_name(k) for k in scan.limited_by[i]]
            for i, axis in enumerate(workspace.AXES)
        },
        "monte_carlo": {
            "n_samples": volume.n_samples,
            "box": volume.box,
            "feasible_fraction": volume.fraction,
            "volume_m3_rad3": volume.volume,
            "standard_error": volume.standard_error,
        },
        "thesis_box_feasible_fraction": in_box.fraction,
        "thesis_box_standard_error": in_box.standard_error,
    }
