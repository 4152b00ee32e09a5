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
