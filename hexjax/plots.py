"""Figures. Functions take arrays (SI) and a path, and write one PNG each; no models here."""

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def _save(fig, path: str | Path) -> Path:
    path = Path(path)
    fig.savefig(path, dpi=120, bbox_inches="tight")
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
    fig, axes = plt.subplots(len(slices), 2, figsize=(10, 4.6 * len(slices)), squeeze=False)
    for row, (title, u_label, v_label, u, v, type1, type2) in enumerate(slices):
        for col, (name, values) in enumerate([("type I", type1), ("type II", type2)]):
            ax = axes[row, col]
            mesh = ax.pcolormesh(u * 1e3, v * 1e3, values, shading="auto", cmap="viridis")
            fig.colorbar(mesh, ax=ax, label=f"{name} measure")
            if boxes is not None:
                (u0, u1), (v0, v1) = np.asarray(boxes[row]) * 1e3
                ax.plot([u0, u1, u1, u0, u0], [v0, v0, v1, v1, v0], "r--", lw=1, label="thesis box")
                ax.legend(loc="upper right", fontsize=8)
            ax.set(title=f"{title}: {name}", xlabel=f"{u_label} [mm]", ylabel=f"{v_label} [mm]")
            ax.set_aspect("equal")
    return _save(fig, path)


_POSE_LABELS = ("x [mm]", "y [mm]", "z [mm]", "roll [deg]", "pitch [deg]", "yaw [deg]")
_POSE_SCALE = np.array([1e3, 1e3, 1e3, 180 / np.pi, 180 / np.pi, 180 / np.pi])  # SI → mm, deg


def pareto_front(objectives: np.ndarray, pick: int, path: str | Path) -> Path:
    """The 3-objective Pareto front with the picked member marked (thesis Fig. 5.15).

    Args:
      objectives: (k, 3) time s, path length m, mean |τ| N·m of the repository.
      pick: row of the picked member.
      path: PNG to write.
    """
    f = np.asarray(objectives)
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    ax.scatter(f[:, 0], f[:, 1] * 1e3, f[:, 2], c=f[:, 2], cmap="viridis", s=14, label="front")
    ax.scatter(*f[pick, :2] * [1, 1e3], f[pick, 2], c="red", s=80, marker="*", label="pick")
    ax.set(xlabel="time [s]", ylabel="path length [mm]", zlabel="mean |τ| [N·m]")
    ax.set_title(f"Pareto front ({len(f)} members)")
    ax.legend()
    return _save(fig, path)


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
    return _save(fig, path)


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
    return _save(fig, path)
