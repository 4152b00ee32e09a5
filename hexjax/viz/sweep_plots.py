"""The sweeps' figures: gain maps of a controller grid, overlaid Pareto fronts, the fastest
motion time over a grid of targets. Arrays (SI) and a path in, one PNG out, as `plots`.

A map's colour bar states the range it spans and that range's share of the largest value,
so that a colour scale stretched over a 1 % spread says so; a quantity the caller found flat
(constant up to round-off, `hexjax.moo.indicators.flat_value`) is drawn at its one value, in
one colour, titled with it, never as structure.
"""

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.cm import ScalarMappable
from matplotlib.colors import ListedColormap, LogNorm, Normalize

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


def _drawn(values: np.ndarray, flat: float | None) -> np.ndarray:
    """What to draw of ``values``: those of a ``flat`` quantity at its one value (NaN kept)."""
    return values if flat is None else np.where(np.isfinite(values), flat, np.nan)


def _title(title: str, flat: float | None) -> str:
    """``title``, and the value of a ``flat`` quantity (None: it varies)."""
    return title if flat is None else f"{title}\nflat: {flat:.6g} (constant up to round-off)"


def _range_label(label: str, values: np.ndarray) -> str:
    """A colour bar's ``label`` with the finite values' range and its share of the largest."""
    finite = values[np.isfinite(values)]
    if not finite.size:
        return label
    lo, hi = finite.min(), finite.max()
    magnitude = max(abs(lo), abs(hi))
    share = f", a spread of {100 * (hi - lo) / magnitude:.3g} % of the largest" if magnitude else ""
    return f"{label}\n{lo:.4g} to {hi:.4g}{share}"


def _heat_map(
    fig, ax, edges, values: np.ndarray, label: str, flat: bool, spanned=None, **style
) -> None:
    """``values (n_u, n_v)`` over the cells between ``edges`` (two arrays) with a colour bar
    that states the range of the values it spans, ``spanned`` (default all: `_range_label`);
    a ``flat`` quantity in one colour and without a colour bar. NaN cells are left out."""
    if flat:
        ax.pcolormesh(*edges, values.T, shading="flat", cmap=ListedColormap(["C0"]))
        return
    mesh = ax.pcolormesh(*edges, values.T, shading="flat", **style)
    fig.colorbar(mesh, ax=ax, label=_range_label(label, values if spanned is None else spanned))


def gain_maps(
    axes: Sequence[Sequence[float]],
    names: Sequence[str],
    logs: Sequence[bool],
    panels: dict[str, np.ndarray],
    diverged: np.ndarray,
    marks: dict[str, Sequence[float]],
    path: str | Path,
    flat: Mapping[str, float] | None = None,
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
      flat: title -> value of the panels constant up to round-off over the grid: drawn at
        that value in one colour (a level line for one parameter), titled with it; None:
        none.
    """
    shape = tuple(len(a) for a in axes)
    fig, plots = plt.subplots(
        1, len(panels), figsize=(6.5 * len(panels), 5), squeeze=False, layout="constrained"
    )
    diverged = np.asarray(diverged, bool).reshape(shape)
    for ax, (title, values) in zip(plots[0], panels.items(), strict=True):
        value = (flat or {}).get(title)
        values = _drawn(np.asarray(values, float).reshape(shape), value)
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
            _heat_map(fig, ax, edges, values, title, value is not None, norm=_grid_norm(values))
            cu, cv = np.meshgrid(u, v, indexing="ij")
            if diverged.any():
                ax.plot(cu[diverged], cv[diverged], "kx", ms=5, label="diverged")
            ax.set(ylabel=names[1], yscale="log" if logs[1] else "linear")
            for (label, point), (marker, colour) in zip(marks.items(), _MARKS, strict=False):
                ax.plot(*point, marker=marker, color=colour, mec="k", ms=14, ls="none", label=label)
        ax.set(xlabel=names[0], xscale="log" if logs[0] else "linear", title=_title(title, value))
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
    axes: Sequence[Sequence[float]],
    names: Sequence[str],
    time: np.ndarray,
    path: str | Path,
    *,
    at_lower: np.ndarray,
    at_floor: np.ndarray,
    interval_lower: float,
    flat: float | None = None,
) -> Path:
    """The fastest feasible motion time over a grid of targets; NaN (none) shown grey, the
    cells whose fastest motion sits on the decision box's lower bound of a knot interval
    marked.

    Args:
      axes: one or two coordinates' values (mm or deg), the first slowest in ``time``.
      names: their names (``x_mm`` …), labelled ``x [mm]`` ….
      time: (n_cells,) s, NaN where no feasible motion was found (or the target is out of
        reach).
      path: PNG to write.
      at_lower: (n_cells,) bool, the fastest motion has a knot interval at ``interval_lower``:
        its time may be the box's, not the limits' (a white marker).
      at_floor: (n_cells,) bool, every interval at it: its time is the least the box allows
        (a black marker), left off the colour scale's range.
      interval_lower: s, the knot intervals' lower bound, for the legend.
      flat: the times' one value where they are constant up to round-off (None: they vary):
        drawn in one colour, the value in the title.
    """
    shape = tuple(len(a) for a in axes)
    time = _drawn(np.asarray(time, float).reshape(shape), flat)
    every = np.asarray(at_floor, bool).reshape(shape)
    some = np.asarray(at_lower, bool).reshape(shape) & ~every
    label = "fastest feasible time [s]"
    fig, ax = plt.subplots(figsize=(7, 5.5), layout="constrained")
    ax.set_facecolor("0.8")  # the NaN cells: unreachable, or nothing feasible found
    if len(axes) == 1:
        centres = (np.asarray(axes[0], float), time)
        ax.plot(*centres, "C0o-")
        ax.set(xlabel=_unit_label(names[0]), ylabel=label)
    else:
        cmap = plt.get_cmap("viridis").with_extremes(bad="0.8")
        edges = [_cell_edges(a, False) for a in axes]
        # The box's least time says nothing of the mechanism: the scale spans the others.
        spanned = time[~every & np.isfinite(time)]
        norm = Normalize(spanned.min(), spanned.max()) if spanned.size else None
        _heat_map(fig, ax, edges, time, label, flat is not None, spanned, cmap=cmap, norm=norm)
        centres = np.meshgrid(*(np.asarray(a, float) for a in axes), indexing="ij")
        ax.set(xlabel=_unit_label(names[0]), ylabel=_unit_label(names[1]))
        ax.set_aspect("equal")
    at = f"at its lower bound, {interval_lower:g} s"
    scaled = len(axes) == 2 and flat is None  # a colour scale, which leaves the floor off
    floor = f"every Δt {at}" + (" (off the colour scale)" if scaled else "")
    for cells, fill, text in ((some, "w", f"a Δt {at}"), (every, "k", floor)):
        if cells.any():
            x, y = (c[cells] for c in centres)
            ax.plot(x, y, "v", mfc=fill, mec="k", ms=8, ls="none", label=text)
    if some.any() or every.any():
        title = "fastest motion on the decision box"  # below the map, hiding no cell
        fig.legend(loc="outside lower center", ncols=2, fontsize=8, title=title, title_fontsize=8)
    title = "Fastest feasible motion from home (grey: unreachable or none found)"
    ax.set_title(_title(title, flat))
    return save_figure(fig, path)
