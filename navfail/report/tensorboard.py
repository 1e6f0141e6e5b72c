"""End-of-fold TensorBoard records: PR curve, HSR-vs-FPR figure, hparams with results."""

from __future__ import annotations

from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from torch.utils.tensorboard import SummaryWriter

from navfail.metrics.functional import HIGH_SEVERITY_COST
from navfail.metrics.sweeps import threshold_sweep


def hsr_fpr_figure(proba: np.ndarray, target: np.ndarray, cost: np.ndarray,
                   threshold: float, title: str = "",
                   min_cost: float = HIGH_SEVERITY_COST) -> plt.Figure:
    s = threshold_sweep(proba, target, cost, min_cost=min_cost)
    fig, ax = plt.subplots(figsize=(4.5, 3.5), dpi=100)
    ax.plot(s["fpr"], s["hsr"], lw=1.5)
    here = int(np.argmin(np.abs(s["threshold"] - threshold)))
    ax.plot(s["fpr"][here], s["hsr"][here], "o", label=f"threshold {threshold:g}")
    ax.set_xlabel("false-positive rate")
    ax.set_ylabel("high-severity recall")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1.01)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    ax.set_title(title or "HSR vs FPR as the threshold moves")
    fig.tight_layout()
    return fig


def write_fold_summary(log_dir: str, proba: np.ndarray, target: np.ndarray, cost: np.ndarray,
                       threshold: float, hparams: dict[str, Any],
                       results: dict[str, float],
                       min_cost: float = HIGH_SEVERITY_COST) -> None:
    """Append the test fold's PR curve, HSR-vs-FPR figure (high severity: cost
    ``>= min_cost``) and hparams to ``log_dir``."""
    w = SummaryWriter(log_dir)
    try:
        w.add_pr_curve("test/pr_curve", np.asarray(target), np.asarray(proba), global_step=0)
        w.add_figure("test/hsr_vs_fpr", hsr_fpr_figure(proba, target, cost, threshold,
                                                           min_cost=min_cost),
                     global_step=0)
        clean = {k: v if isinstance(v, int | float | str | bool) else str(v)
                 for k, v in hparams.items()}
        metrics = {f"hparam/{k}": float(v) for k, v in results.items()
                   if isinstance(v, int | float) and np.isfinite(v)}
        w.add_hparams(clean, metrics, run_name=".")
        for k, v in results.items():
            if isinstance(v, int | float) and np.isfinite(v):
                w.add_scalar(f"test/{k}", float(v), 0)
    finally:
        w.close()
