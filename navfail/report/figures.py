"""Figures of the product (PNG): one replayed episode; :func:`save_png`, the atomic writer
every figure goes through (the study's figures use it too)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from navfail.files import atomic_write

OURS, PAPER = "#4c72b0", "#c44e52"


def save_png(fig: plt.Figure, path: Path, dpi: float | None = None) -> str:
    """Write ``fig`` to ``path`` atomically and close it; the file name."""
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=dpi))
    plt.close(fig)
    return path.name


def replay_episode(x: np.ndarray, y: np.ndarray, probability: np.ndarray, alert: np.ndarray,
                   severity: np.ndarray, title: str, path: Path,
                   start: tuple[float, float] | None = None,
                   goal: tuple[float, float] | None = None,
                   reference: np.ndarray | None = None,
                   threshold: float | None = None) -> str:
    """One replayed episode: the trajectory coloured by predicted risk, alerts outlined,
    near-misses and collisions marked; beside it probability and events over time."""
    fig, (ax, at) = plt.subplots(1, 2, figsize=(9.0, 3.6),
                                 gridspec_kw={"width_ratios": [1.0, 1.4]})
    p = np.where(np.isnan(probability), 0.0, probability)
    if reference is not None:
        ax.plot(reference[:, 0], reference[:, 1], color="0.7", lw=1, ls="--",
                label="reference")
    ax.plot(x, y, color="0.85", lw=0.8, zorder=1)
    sc = ax.scatter(x, y, c=p, cmap="viridis", vmin=0.0, vmax=1.0, s=7, zorder=2)
    ax.scatter(x[alert], y[alert], facecolors="none", edgecolors="k", s=22, lw=0.5,
               zorder=3, label="alert")
    for level, colour, name in ((2, "#dd8452", "near-miss"), (3, "#c44e52", "collision")):
        m = severity == level
        if m.any():
            ax.scatter(x[m], y[m], marker="x", color=colour, s=16, lw=0.8, zorder=4,
                       label=name)
    if start is not None:
        ax.plot(*start, "s", color="0.3", ms=5)
    if goal is not None:
        ax.plot(*goal, "*", color="0.3", ms=9)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=6, loc="best")
    fig.colorbar(sc, ax=ax, fraction=0.046, pad=0.02, label="P(failure ahead)")
    k = np.arange(len(p))
    at.plot(k, probability, color=OURS, lw=1, label="probability")
    at.fill_between(k, 0, 1, where=alert, color=OURS, alpha=0.15, step="mid", label="alert")
    for level, colour, name in ((1, "#8172b3", "path deviation"), (2, "#dd8452", "near-miss"),
                                (3, "#c44e52", "collision")):
        m = severity == level
        if m.any():
            at.plot(k[m], np.full(m.sum(), 1.04), "|", color=colour, ms=6, label=name)
    if threshold is not None:
        at.axhline(threshold, color="0.4", lw=0.8, ls="--", label="threshold")
    at.set_ylim(0, 1.4)
    at.set_yticks([0.0, 0.2, 0.4, 0.6, 0.8, 1.0])
    at.set_xlabel("tick")
    at.set_ylabel("probability")
    at.legend(fontsize=6, loc="upper right", ncol=3, framealpha=0.9)
    fig.suptitle(title, fontsize=9)
    return save_png(fig, path)
