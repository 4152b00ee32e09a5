"""Figures. Functions take arrays (SI) and a path, and write one PNG each; no models here.

The sweeps' figures (gain maps, overlaid fronts, the fastest time over a grid) are
`hexjax.viz.sweep_plots`'.
"""

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import (  # noqa: E402
    LogFormatterSciNotation,
    MaxNLocator,
    NullFormatter,
    ScalarFormatter,
)


def save_figure(fig, path: str | Path, *, tight: bool = True) -> Path:
    """Writes ``fig`` to ``path``, cropped to what it draws when ``tight`` (which draws it
    twice: leave it to figures whose margins are fixed to fit)."""
    path = Path(path)
    fig.savefig(path, dpi=120, bbox_inches="tight" if tight else None)
    plt.close(fig)
    return path


def workspace_slices(
    slices: Sequence[tuple[str, str, str, np.ndarray, np.ndarray, np.ndarray, np.ndarray]],
    path: str | Path,
    boxes: Sequence[np.ndarray] | None = None,
) -> Path:
    """Constant-orientation slices coloured by the type I and type II measures.

    Args:
      slices: per slice `(title, u_label, v_label, u (nu,) m, v (nv,) m, type1 (nv, nu),
        type2 (nv, nu))`; NaN marks infeasible points.
      path: PNG to write.
      boxes: optional, per slice, a rectangle `[[u_lo, u_hi], [v_lo, v_hi]]` (m) to draw
        (e.g. the thesis's workspace box).
    """
    fig, axes = plt.subplots(
        len(slices), 2, figsize=(12, 5 * len(slices)), squeeze=False, layout="constrained"
    )
    for row, (title, u_label, v_label, u, v, type1, type2) in enumerate(slices):
        for col, (name, values) in enumerate([("type I", type1), ("type II", type2)]):
            ax = axes[row, col]
            mesh = ax.pcolormesh(u * 1e3, v * 1e3, values, shading="auto", cmap="viridis")
            # In the axes' own box, so that it is as tall as the axes' equal-aspect box.
            fig.colorbar(mesh, cax=ax.inset_axes([1.03, 0, 0.04, 1]), label=f"{name} measure")
            if boxes is not None:
                (u0, u1), (v0, v1) = np.asarray(boxes[row]) * 1e3
                ax.plot([u0, u1, u1, u0, u0], [v0, v0, v1, v1, v0], "r--", lw=1, label="thesis box")
                ax.legend(loc="upper right", fontsize=8)
            ax.set(title=f"{title}: {name}", xlabel=f"{u_label} [mm]", ylabel=f"{v_label} [mm]")
            ax.set_aspect("equal")
    return save_figure(fig, path)


# --- Closed-loop runs (thesis Figs 5.21–5.46). -------------------------------------------------

_POSE_LABELS = ("x [mm]", "y [mm]", "z [mm]", "roll [deg]", "pitch [deg]", "yaw [deg]")
_POSE_SCALE = np.array([1e3, 1e3, 1e3, 180 / np.pi, 180 / np.pi, 180 / np.pi])  # SI → mm, deg


def _few_ticks_3d(ax) -> None:
    """Few, round ticks on each axis of a 3-D view, whose foreshortened axes crowd labels."""
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(4, steps=[1, 2, 5, 10]))


def path_3d(desired: np.ndarray, actual: np.ndarray, path: str | Path, title: str = "") -> Path:
    """3-D view of the plate position: desired (N, 3) m against the plant's (N, 3) m."""
    fig = plt.figure(figsize=(6, 5.5))
    ax = fig.add_subplot(projection="3d")
    ax.plot(*(np.asarray(desired) * 1e3).T, "k--", lw=1, label="desired")
    ax.plot(*(np.asarray(actual) * 1e3).T, "C0", lw=1, label="plant")
    ax.set(xlabel="x [mm]", ylabel="y [mm]", zlabel="z [mm]", title=title)
    _few_ticks_3d(ax)
    ax.legend()
    return save_figure(fig, path)


def pose_tracking(
    t: np.ndarray, desired: np.ndarray, actual: np.ndarray, path: str | Path, title: str = ""
) -> Path:
    """Per-axis tracking (left) and error (right) of the plate pose; poses (N, 6) SI, t (N,) s."""
    desired, actual = np.asarray(desired) * _POSE_SCALE, np.asarray(actual) * _POSE_SCALE
    fig, axes = plt.subplots(6, 2, figsize=(11, 13), sharex=True, layout="constrained")
    for i, label in enumerate(_POSE_LABELS):
        axes[i, 0].plot(t, desired[:, i], "k--", lw=1, label="desired")
        axes[i, 0].plot(t, actual[:, i], "C0", lw=1, label="plant")
        axes[i, 0].set_ylabel(label)
        axes[i, 1].plot(t, actual[:, i] - desired[:, i], "C3", lw=1)
        axes[i, 1].set_ylabel(f"error {label}")
    axes[0, 0].legend(fontsize=8)
    axes[0, 0].set_title(title)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    return save_figure(fig, path)


def joint_tracking(
    t: np.ndarray,
    desired: np.ndarray,
    actual: np.ndarray,
    path: str | Path,
    title: str = "",
    labels: tuple[str, str] = ("desired", "plant"),
) -> Path:
    """Crank angles of the six servos: desired (N, 6) rad against the plant's (N, 6) rad (or
    any two such, as `labels` name them; NaN rows break the lines)."""
    fig, axes = plt.subplots(3, 2, figsize=(11, 8), sharex=True, layout="constrained")
    for i, ax in enumerate(axes.flat):
        ax.plot(t, np.degrees(desired[:, i]), "k--", lw=1, label=labels[0])
        ax.plot(t, np.degrees(actual[:, i]), "C0", lw=1, label=labels[1])
        ax.set(ylabel=f"q{i + 1} [deg]")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(title)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    return save_figure(fig, path)


def servo_response(
    t: np.ndarray,
    runs: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]],
    path: str | Path,
    servo: int = 1,
) -> Path:
    """One servo's angle, speed, acceleration and torque, for one or more runs (overlaid).

    Args:
      t: (N,) s.
      runs: label -> (angle rad, speed rad/s, acceleration rad/s², torque N·m), each (N,).
      path: PNG to write.
      servo: the servo's number, for the labels.
    """
    labels = (f"q{servo} [deg]", f"q̇{servo} [deg/s]", f"q̈{servo} [deg/s²]", f"τ{servo} [N·m]")
    scales = (180 / np.pi, 180 / np.pi, 180 / np.pi, 1.0)
    fig, axes = plt.subplots(4, 1, figsize=(9, 10), sharex=True, layout="constrained")
    for name, signals in runs.items():
        for ax, signal, scale in zip(axes, signals, scales, strict=True):
            ax.plot(t, np.asarray(signal) * scale, lw=0.8, label=name)
    for ax, label in zip(axes, labels, strict=True):
        ax.set_ylabel(label)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("t [s]")
    return save_figure(fig, path)


def _plain_y(ax, rel: float = 1e-3) -> None:
    """Plain y tick labels, no offset (``1e-15+5e-3``), the limits widened to ±``rel`` of
    their size where the values are that nearly constant."""
    ax.ticklabel_format(axis="y", useOffset=False)
    low, high = ax.get_ylim()
    centre, half = (low + high) / 2, (high - low) / 2
    half = max(half, rel * abs(centre))
    ax.set_ylim(centre - half, centre + half)


def adaptive_gains(
    t: np.ndarray, kp: np.ndarray, kd: np.ndarray, path: str | Path, title: str = ""
) -> Path:
    """Diagonals of the adaptive gains over time: K_p (N, 6) N·m/rad, K_d (N, 6) N·m·s/rad."""
    fig, axes = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True, layout="constrained")
    for i in range(np.shape(kp)[1]):
        axes[0].plot(t, kp[:, i], lw=1, label=f"joint {i + 1}")
        axes[1].plot(t, kd[:, i], lw=1)
    axes[0].set(ylabel="K_p diagonal [N·m/rad]", title=title)
    axes[1].set(ylabel="K_d diagonal [N·m·s/rad]", xlabel="t [s]")
    axes[0].legend(fontsize=8, ncol=3)
    for ax in axes:
        _plain_y(ax)
    return save_figure(fig, path)


_OBJECTIVE_AXES = (("time [s]", 1.0), ("path length [mm]", 1e3), ("mean |τ| [N·m]", 1.0))


def dominated_staircase(points: np.ndarray, corner: np.ndarray) -> np.ndarray:
    """Outline of the region that 2-D points dominate (both coordinates minimised).

    The region is the union of the quadrants ``[x_i, ∞) × [y_i, ∞)``, cut at ``corner``.

    Args:
      points: (k, 2) points, k >= 1.
      corner: (2,) the upper-right corner to cut the region at (>= every point).

    Returns:
      (2m + 2, 2) vertices of the polygon, counter-clockwise from the corner's top edge: down
      the first non-dominated point's column, along the staircase, out to the corner's side.
    """
    order = np.lexsort((points[:, 1], points[:, 0]))  # by x, then y
    front, lowest = [], np.inf
    for x, y in points[order]:
        if y < lowest:  # not dominated by a point of smaller x
            front.append((x, y))
            lowest = y
    front = np.asarray(front)
    steps = [(front[0, 0], corner[1])]
    for i, (x, y) in enumerate(front):
        if i > 0:
            steps.append((x, front[i - 1, 1]))
        steps.append((x, y))
    steps += [(corner[0], front[-1, 1]), tuple(corner)]
    return np.asarray(steps)


def pareto_front(
    objectives: np.ndarray,
    pick: int,
    path: str | Path,
    *,
    equal_weights_pick: int | None = None,
    feasible: np.ndarray | None = None,
) -> Path:
    """The 3-objective Pareto front: the 3-D view and its three pairwise projections.

    Each projection (time–length, time–torque, length–torque) colours the members by the
    third objective, shades the region the members dominate in that plane, and marks the
    pick; the 3-D view is thesis Fig. 5.15.

    Args:
      objectives: (k, 3) time s, path length m, mean |τ| N·m of the repository.
      pick: row of the picked member.
      path: PNG to write.
      equal_weights_pick: row of the equal-weights ("average best") member, marked where
        it is not the pick (the pick was made with other weights).
      feasible: (k,) bool, which members are feasible (default: all); the others are
        drawn as crosses and left out of the shading.
    """
    shown = np.asarray(objectives) * np.array([scale for _, scale in _OBJECTIVE_AXES])
    ok = np.ones(len(shown), bool) if feasible is None else np.asarray(feasible, bool)
    other = equal_weights_pick if equal_weights_pick not in (None, pick) else None
    # A fixed layout that fits its labels: constrained costs 3 s more a front, a tight crop 0.35 s.
    fig = plt.figure(figsize=(11, 8.5))
    grid = fig.add_gridspec(
        2, 2, left=0.08, right=0.97, bottom=0.11, top=0.95, wspace=0.3, hspace=0.25
    )
    ax = fig.add_subplot(grid[0, 0], projection="3d")
    ax.scatter(*shown[ok].T, c=shown[ok, 2], cmap="viridis", s=14)
    ax.scatter(*shown[~ok].T, c="grey", marker="x", s=14)
    ax.scatter(*shown[pick], c="red", s=120, marker="*", depthshade=False)
    if other is not None:
        ax.scatter(*shown[other], facecolors="none", edgecolors="k", s=80, marker="D")
    ax.set(xlabel=_OBJECTIVE_AXES[0][0], ylabel=_OBJECTIVE_AXES[1][0])
    ax.set_zlabel(_OBJECTIVE_AXES[2][0])
    _few_ticks_3d(ax)
    ax.set_title(f"Pareto front ({len(shown)} members, {int(ok.sum())} feasible)")
    for cell, (i, j) in zip([(0, 1), (1, 0), (1, 1)], [(0, 1), (0, 2), (1, 2)], strict=True):
        ax = fig.add_subplot(grid[cell])
        k = 3 - i - j  # the third objective, shown by colour
        points = shown[:, [i, j]]
        low, high = points.min(axis=0), points.max(axis=0)
        pad = 0.08 * np.where(high > low, high - low, np.abs(high) + 1e-9)
        corner = high + pad
        if ok.any():
            region = dominated_staircase(points[ok], corner)
            ax.fill(*region.T, color="0.85", zorder=0, label="dominated in this plane")
        dots = ax.scatter(*points[ok].T, c=shown[ok, k], cmap="viridis", s=16, zorder=2)
        if (~ok).any():
            ax.scatter(*points[~ok].T, c="grey", marker="x", s=16, label="infeasible", zorder=2)
        ax.scatter(*points[pick], c="red", s=160, marker="*", label="pick", zorder=4)
        if other is not None:
            ax.scatter(
                *points[other],
                facecolors="none",
                edgecolors="k",
                s=90,
                marker="D",
                label="equal-weights pick",
                zorder=3,
            )
        fig.colorbar(dots, ax=ax, label=_OBJECTIVE_AXES[k][0])
        ax.set(xlim=(low[0] - pad[0], corner[0]), ylim=(low[1] - pad[1], corner[1]))
        ax.set(xlabel=_OBJECTIVE_AXES[i][0], ylabel=_OBJECTIVE_AXES[j][0])
        ax.grid(alpha=0.3)
    fig.legend(*ax.get_legend_handles_labels(), loc="lower center", ncol=4)
    return save_figure(fig, path, tight=False)


def task_space_path(
    t: np.ndarray, pose: np.ndarray, start: np.ndarray, end: np.ndarray, path: str | Path
) -> Path:
    """Pose coordinates against time and the translation path in 3-D (thesis Fig. 5.16).

    Args:
      t: (N,) time, s.
      pose: (N, 6) poses, SI.
      start, end: (6,) start and target poses, SI.
      path: PNG to write.
    """
    shown, ends = pose * _POSE_SCALE, np.stack([start, end]) * _POSE_SCALE
    fig = plt.figure(figsize=(14, 6), layout="constrained")
    grid = fig.add_gridspec(2, 4)
    for i, label in enumerate(_POSE_LABELS):
        ax = fig.add_subplot(grid[i // 3, i % 3])
        ax.plot(t, shown[:, i])
        ax.plot([t[0], t[-1]], ends[:, i], "ko", ms=4)
        ax.set(xlabel="t [s]", ylabel=label)
        ax.grid(alpha=0.3)
    ax = fig.add_subplot(grid[:, 3], projection="3d")
    ax.plot(*shown[:, :3].T)
    ax.scatter(*ends[:, :3].T, c=["green", "red"], s=30)
    ax.set(xlabel="x [mm]", ylabel="y [mm]", zlabel="z [mm]", title="translation path")
    _few_ticks_3d(ax)
    return save_figure(fig, path)


def joint_space_motion(
    t: np.ndarray, series: Sequence[np.ndarray], limits: Sequence[float], path: str | Path
) -> Path:
    """Crank angles, speeds, accelerations and torques against their limits (Figs 5.17–5.18).

    Args:
      t: (N,) time, s.
      series: (N, 6) each: angles rad, speeds rad/s, accelerations rad/s², torques N·m.
      limits: the four symmetric limits in the same units, drawn as green lines.
      path: PNG to write.
    """
    labels = ("λ [deg]", "λ̇ [deg/s]", "λ̈ [deg/s²]", "τ [N·m]")
    scales = (np.degrees(1.0),) * 3 + (1.0,)
    fig, axes = plt.subplots(4, 1, figsize=(9, 11), sharex=True, layout="constrained")
    for ax, values, limit, label, scale in zip(axes, series, limits, labels, scales, strict=True):
        for leg in range(values.shape[1]):
            ax.plot(t, values[:, leg] * scale, lw=1, label=f"servo {leg + 1}")
        for sign in (-1, 1):
            ax.axhline(sign * limit * scale, color="green", lw=1.5)
        ax.set(ylabel=label)
        ax.grid(alpha=0.3)
    axes[0].legend(ncol=6, fontsize=8, loc="upper center")
    axes[-1].set(xlabel="t [s]")
    return save_figure(fig, path)


LEGEND_SCENARIOS = 10  # training scenarios `tuning_loss` names one by one; more are drawn grey


def tuning_loss(history: np.ndarray, titles: Sequence[str], path: str | Path) -> Path:
    """The tuning loss over the optimiser steps: total and per training scenario.

    Args:
      history: (steps, 1 + S) the total loss, then each scenario's, per step.
      titles: (S,) the training scenarios' titles.
      path: PNG to write.
    """
    history = np.asarray(history).reshape(-1, 1 + len(titles))
    steps = np.arange(1, history.shape[0] + 1)
    fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    many = len(titles) > LEGEND_SCENARIOS  # then one grey line each, one legend entry
    for column, title in enumerate(titles, start=1):
        label = title if not many else ("each scenario" if column == 1 else None)
        style = dict(color="0.6", lw=0.6, alpha=0.6) if many else dict(lw=1, alpha=0.8)
        ax.plot(steps, history[:, column], label=label, **style)
    ax.plot(steps, history[:, 0], "k", lw=2.5, label="total (mean)")
    ax.set(xlabel="step", ylabel="loss (1 = the thesis's parameters)", yscale="log")
    ax.set_title("Gradient tuning of the ASMC")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    low, high = ax.get_ylim()
    if high < 10 * low:  # under a decade, where the log ticks label one or two values
        ax.yaxis.set(major_locator=MaxNLocator(8), major_formatter=ScalarFormatter())
        ax.yaxis.set_minor_formatter(NullFormatter())
    else:  # over a decade: label some of the 2 … 9 ticks too, up to two decades
        ax.yaxis.set_minor_formatter(LogFormatterSciNotation(minor_thresholds=(2, 1)))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    return save_figure(fig, path)
