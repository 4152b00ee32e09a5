"""The sweeps' figures: gain maps of a controller grid, overlaid Pareto fronts, the fastest
motion time over a grid of targets. Arrays (SI) and a path in, one PNG out, as `plots`."""

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.cm import ScalarMappable
from matplotlib.colors import LogNorm, Normalize

from hexjax.viz.plots import plt, save_figure  # pyplot, as plots sets it up (Agg)

__all__ = ["fastest_time_map", "gain_maps", "overlaid_fronts"]


_MARKS = (("*", "red"), ("D", "white"), ("^", "orange"))  # marked points of a grid


def _grid_norm(values: np.ndarray):
    """A log colour scale where the values are positive and span a decade or more."""
    finite = values[np.isfinite(values)]
    if finite.size and finite.min() > 0 and finite.max() >= 10 * finite.min():
        return LogNorm(finite.min(), finite.max())
    return None


def _cell_edges(centres: Sequence[float], log: bool) -> np.ndarray:
    """Edges of the cells centred on ``centres``, midway in the axis's own space: geometric
    midpoints on a log axis, arithmetic on a linear one; the outer edges half a step out
    (half a unit, or a factor e^0.5 on a log axis, for a single value)."""
    c = np.log(centres) if log else np.asarray(centres, float)
    half = np.diff(c) / 2 if len(c) > 1 else np.array([0.5])
    edges = np.concatenate([[c[0] - half[0]], c[:-1] + half, [c[-1] + half[-1]]])
    return np.exp(edges) if log else edges


def gain_maps(
    axes: Sequence[Sequence[float]],
    names: Sequence[str],
    logs: Sequence[bool],
    panels: dict[str, np.ndarray],
    diverged: np.ndarray,
    marks: dict[str, Sequence[float]],
    path: str | Path,
) -> Path:
    """Figures of a grid over one or two parameters: a heat map (or a curve) per panel.

    Args:
      axes: each parameter's values (one or two axes); the grid's cells run over them with
        the first axis slowest.
      names: the parameters' names, for the labels.
      logs: whether each axis is spaced geometrically (a log scale).
      panels: title -> (n_cells,) figure of each cell.
      diverged: (n_cells,) bool, cells whose run diverged: crossed out.
      marks: label -> the point (one value a parameter) to mark, e.g. the thesis's.
      path: PNG to write.
    """
    shape = tuple(len(a) for a in axes)
    fig, plots = plt.subplots(
        1, len(panels), figsize=(6.5 * len(panels), 5), squeeze=False, layout="constrained"
    )
    diverged = np.asarray(diverged, bool).reshape(shape)
    for ax, (title, values) in zip(plots[0], panels.items(), strict=True):
        values = np.asarray(values, float).reshape(shape)
        if len(axes) == 1:
            ax.plot(axes[0], values, "C0.-")
            if diverged.any():
                ax.plot(np.asarray(axes[0])[diverged], values[diverged], "kx", label="diverged")
            ax.set(ylabel=title, yscale="log" if _grid_norm(values) else "linear")
            for i, (label, point) in enumerate(marks.items()):
                ax.axvline(point[0], color=f"C{i + 1}", ls="--", label=label)
        else:
            u, v = np.asarray(axes[0]), np.asarray(axes[1])
            edges = [_cell_edges(a, log) for a, log in zip((u, v), logs, strict=True)]
            mesh = ax.pcolormesh(*edges, values.T, shading="flat", norm=_grid_norm(values))
            fig.colorbar(mesh, ax=ax, label=title)
            cu, cv = np.meshgrid(u, v, indexing="ij")
            if diverged.any():
                ax.plot(cu[diverged], cv[diverged], "kx", ms=5, label="diverged")
            ax.set(ylabel=names[1], yscale="log" if logs[1] else "linear")
            for (label, point), (marker, colour) in zip(marks.items(), _MARKS, strict=False):
                ax.plot(*point, marker=marker, color=colour, mec="k", ms=14, ls="none", label=label)
        ax.set(xlabel=names[0], xscale="log" if logs[0] else "linear", title=title)
        ax.legend(fontsize=8)
    return save_figure(fig, path)


def overlaid_fronts(fronts: np.ndarray, labels: Sequence[str], path: str | Path) -> Path:
    """Several 3-objective fronts overlaid: time against mean |τ|, and time against length.

    Args:
      fronts: (P, k, 3) time s, path length m, mean |τ| N·m; NaN rows are padding.
      labels: (P,) a legend entry a front (for up to 12 fronts; past that, a colour bar over
        the fronts' order names the first and the last).
      path: PNG to write.
    """
    fronts = np.asarray(fronts, float)
    colours = plt.get_cmap("viridis")(np.linspace(0, 1, max(len(fronts), 2)))
    fig, axes = plt.subplots(1, 2, figsize=(13, 5), layout="constrained")
    for front, label, colour in zip(fronts, labels, colours, strict=False):
        front = front[np.all(np.isfinite(front), axis=1)]
        axes[0].scatter(front[:, 0], front[:, 2], s=8, color=colour, label=label)
        axes[1].scatter(front[:, 0], front[:, 1] * 1e3, s=8, color=colour)
    axes[0].set(xlabel="time [s]", ylabel="mean |τ| [N·m]", title=f"{len(fronts)} fronts")
    axes[1].set(xlabel="time [s]", ylabel="path length [mm]")
    if len(fronts) <= 12:
        axes[0].legend(fontsize=7)
    else:
        order = ScalarMappable(Normalize(0, len(fronts) - 1), "viridis")
        bar = fig.colorbar(order, ax=axes, location="bottom", shrink=0.6, aspect=40)
        bar.set_ticks([0, len(fronts) - 1], labels=[labels[0], labels[-1]])
        bar.set_label("front, in the order of sweep.csv")
    for ax in axes:
        ax.grid(alpha=0.3)
    return save_figure(fig, path)


def _unit_label(name: str) -> str:
    """A column's name as an axis label: ``x_mm`` -> ``x [mm]``, ``roll_deg`` -> ``roll [deg]``."""
    stem, _, unit = name.rpartition("_")
    return f"{stem} [{unit}]" if stem else name


def fastest_time_map(
    axes: Sequence[Sequence[float]], names: Sequence[str], time: np.ndarray, path: str | Path
) -> Path:
    """The fastest feasible motion time over a grid of targets; NaN (none) shown grey.

    Args:
      axes: one or two coordinates' values (mm or deg), the first slowest in ``time``.
      names: their names (``x_mm`` …), labelled ``x [mm]`` ….
      time: (n_cells,) s, NaN where no feasible motion was found (or the target is out of
        reach).
      path: PNG to write.
    """
    shape = tuple(len(a) for a in axes)
    time = np.ma.masked_invalid(np.asarray(time, float).reshape(shape))
    fig, ax = plt.subplots(figsize=(7, 5.5), layout="constrained")
    ax.set_facecolor("0.8")  # the masked cells: unreachable, or nothing feasible found
    if len(axes) == 1:
        ax.plot(axes[0], time, "C0o-")
        ax.set(xlabel=_unit_label(names[0]), ylabel="fastest feasible time [s]")
    else:
        cmap = plt.get_cmap("viridis").with_extremes(bad="0.8")
        mesh = ax.pcolormesh(axes[0], axes[1], time.T, shading="nearest", cmap=cmap)
        fig.colorbar(mesh, ax=ax, label="fastest feasible time [s]")
        ax.set(xlabel=_unit_label(names[0]), ylabel=_unit_label(names[1]))
        ax.set_aspect("equal")
    ax.set_title("Fastest feasible motion from home (grey: unreachable or none found)")
    return save_figure(fig, path)
