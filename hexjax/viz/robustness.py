"""Figures of a tuning's robustness: how tuned parameters fare on plants they never saw."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["loss_against_rollouts", "ratio_scatter"]


def ratio_scatter(ratios: np.ndarray, chatter_margin: float, path: str | Path) -> Path:
    """Each held-out plant's RMSE ratio against its chattering ratio, log axes.

    The shaded quadrant is where the tuned parameters dominate: RMSE ratio above 1 (before
    over after: they track better) and chattering ratio at most 1 + ``chatter_margin``
    (after over before).

    Args:
      ratios: (S, 2) per plant, the RMSE ratio and the chattering ratio.
      chatter_margin: the chattering the dominating quadrant allows beyond 1.
      path: PNG to write.
    """
    rmse, chatter = np.asarray(ratios, dtype=float).T
    dominates = (rmse > 1) & (chatter <= 1 + chatter_margin)
    fig, ax = plt.subplots(figsize=(6.5, 5), constrained_layout=True)
    ax.scatter(chatter[dominates], rmse[dominates], s=14, c="tab:green", label="dominated")
    ax.scatter(chatter[~dominates], rmse[~dominates], s=14, c="tab:red", label="not dominated")
    ax.set(xscale="log", yscale="log")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.axvline(1 + chatter_margin, color="k", lw=0.8, ls="--")
    (x_low, _), (_, y_high) = ax.get_xlim(), ax.get_ylim()
    ax.fill_between([x_low, 1 + chatter_margin], 1.0, y_high, color="tab:green", alpha=0.08)
    ax.set(
        xlabel="chattering, tuned / before",
        ylabel="worst-axis RMSE, before / tuned",
        title=f"Held-out plants: tuned parameters dominate on {100 * np.mean(dominates):.0f} %",
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def loss_against_rollouts(curves: dict[str, np.ndarray], scenarios: int, path: str | Path) -> Path:
    """Each tuner's best loss so far against the closed-loop rollouts it has run.

    Args:
      curves: {tuner: (E,) best loss after each of its E loss evaluations}.
      scenarios: S, the rollouts of one loss evaluation.
      path: PNG to write.
    """
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    for name, curve in curves.items():
        curve = np.asarray(curve, dtype=float)
        ax.step(scenarios * np.arange(1, curve.size + 1), curve, where="post", label=name)
    ax.set(xlabel="closed-loop rollouts", ylabel="best loss so far", xscale="log", yscale="log")
    ax.set_title("Tuning the ASMC: loss against rollouts, one loss and batch for all")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
