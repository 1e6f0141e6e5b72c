"""The reproduction report's figures (PNG), ours beside the paper's values."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from navfail.metrics.functional import HIGH_SEVERITY_COST
from navfail.metrics.sweeps import threshold_sweep
from navfail.report.figures import OURS, PAPER, save_png


def figure1(results: dict[str, dict[str, dict]], t1: dict, t2: dict, path: Path) -> str:
    """F1, HSR and CW-F1 per model, standard vs cost-sensitive; the paper's as markers."""
    models = list(results)
    # the paper's Table 1 and 2 values of each (model, approach), merged per key
    ref_tab = {k: {**t1.get(k, {}), **t2.get(k, {})} for k in t1.keys() | t2.keys()}
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6), dpi=110)
    x = np.arange(len(models))
    for ax, (metric, title) in zip(axes, (("f1", "F1"), ("hsr", "high-severity recall"),
                                          ("cw_f1", "cost-weighted F1")), strict=True):
        for j, (a, shade) in enumerate((("standard", 0.45), ("cost_sensitive", 1.0))):
            ours = [results[m][a][metric]["mean"] for m in models]
            err = [results[m][a][metric]["std"] for m in models]
            ax.bar(x + (j - 0.5) * 0.38, ours, 0.38, yerr=err, color=OURS, alpha=shade,
                   label=f"ours {a}")
            ref = [ref_tab.get((m, a), {}).get(metric, np.nan) for m in models]
            ax.plot(x + (j - 0.5) * 0.38, ref, "D", color=PAPER, ms=5,
                    label="paper" if j == 1 else None, alpha=shade)
        ax.set_xticks(x, models)
        ax.set_ylim(0, 1.05)
        ax.set_title(title, fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(fontsize=7, loc="lower left")
    fig.suptitle("Figure 1: standard (class-balanced) vs cost-sensitive (fixed) training",
                 fontsize=10)
    return save_png(fig, path)


def figure2(results: dict[str, dict], t9: dict, path: Path) -> str:
    """Collision recall and missed collision cost per method."""
    names = list(results)
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.5), dpi=110)
    x = np.arange(len(names))
    for ax, metric, title in ((axes[0], "collision_recall", "collision recall (cost-25)"),
                              (axes[1], "missed_collision_cost",
                               "missed collision cost per fold")):
        ax.bar(x - 0.2, [results[n][metric]["mean"] for n in names], 0.4,
               yerr=[results[n][metric]["std"] for n in names], color=OURS, label="ours")
        ax.bar(x + 0.2, [t9[n][metric] for n in names], 0.4, color=PAPER, label="paper")
        for i, n in enumerate(names):
            ax.annotate(f"FPR {results[n]['fpr']['mean']:.2f}", (x[i] - 0.2, 0), fontsize=7,
                        ha="center", va="bottom", color="white")
        ax.set_xticks(x, [n.replace("_", "-") for n in names], fontsize=8)
        ax.set_title(title, fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("Figure 2: collision-specific detection", fontsize=10)
    return save_png(fig, path)


def sweep(proba: np.ndarray, target: np.ndarray, cost: np.ndarray, n_folds: int,
          n: int = 201, min_cost: float = HIGH_SEVERITY_COST) -> dict[str, np.ndarray]:
    """HSR (cost ``>= min_cost``), FPR and missed cost per fold as the threshold moves
    (pooled test folds)."""
    s = threshold_sweep(proba, target, cost, n, min_cost=min_cost)
    # close the curve at "never alert" (a threshold above 1)
    total = float(np.asarray(cost, dtype=np.float64)[np.asarray(target) == 1].sum())
    return {"threshold": np.append(s["threshold"], np.inf), "hsr": np.append(s["hsr"], 0.0),
            "fpr": np.append(s["fpr"], 0.0),
            "missed_cost": np.append(s["missed_cost"], total) / n_folds}


def frontier(curves: dict[str, dict[str, np.ndarray]], points: dict[str, dict[str, Any]],
             path: Path, extra: dict[str, dict[str, float]] | None = None,
             rules: dict[str, dict[str, np.ndarray]] | None = None) -> str:
    """The safety frontier: HSR and missed cost against FPR, one curve per condition;
    ``points`` are the paper's operating points, ``extra`` our other ones, ``rules`` the
    hand rules' curves (dashed, a dot at their configured limit)."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), dpi=110)
    for name, p in (extra or {}).items():
        for ax, metric in zip(axes, ("hsr", "missed_cost"), strict=True):
            ax.plot(p["fpr"], p[metric], "s", ms=7, color="#555555",
                    label=name if ax is axes[0] else None)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (name, s) in enumerate(curves.items()):
        col = colors[i % len(colors)]
        at = int(np.argmin(np.abs(s["threshold"] - 0.5)))
        for ax, metric in zip(axes, ("hsr", "missed_cost"), strict=True):
            ax.plot(s["fpr"], s[metric], color=col, lw=1.4, label=f"{name} (ours)")
            ax.plot(s["fpr"][at], s[metric][at], "o", color=col)
    for j, (name, s) in enumerate((rules or {}).items()):
        col = colors[(len(curves) + j) % len(colors)]
        at = int(np.argmin(np.abs(s["threshold"] - 0.5)))
        for ax, metric in zip(axes, ("hsr", "missed_cost"), strict=True):
            ax.plot(s["fpr"], s[metric], "--", color=col, lw=1.2,
                    label=name if ax is axes[0] else None)
            ax.plot(s["fpr"][at], s[metric][at], "o", color=col, mfc="white")
    for i, (name, p) in enumerate(points.items()):
        col = colors[i % len(colors)] if name in curves else "#555555"
        for ax, metric in zip(axes, ("hsr", "missed_cost"), strict=True):
            ax.plot(p["fpr"], p[metric], "*", ms=11, color=col, mec="black", mew=0.6,
                    label=f"{name} (paper)" if ax is axes[0] else None)
    axes[0].plot([0, 1], [0, 1], ":", color="grey", lw=1, label="random alerting (trivial)")
    axes[0].set_ylabel("high-severity recall")
    axes[1].set_ylabel("missed cost per test fold")
    axes[1].set_yscale("symlog", linthresh=10)
    for ax in axes:
        ax.set_xlabel("false-positive rate")
        ax.set_xlim(0, 1)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="lower right")
    fig.suptitle("Safety frontier (LR; dashed: hand rules): curves sweep the threshold, dots "
                 "= 0.5 (a rule's own limit), stars = the paper's operating points",
                 fontsize=10)
    return save_png(fig, path)


def lambda_curve(points: list[tuple[float, dict]], ref: dict[float, dict], path: Path) -> str:
    """HSR, F1 and FPR against lambda; the paper's end points as markers."""
    lam = [p[0] for p in points]
    fig, ax = plt.subplots(figsize=(5.5, 3.8), dpi=110)
    for metric, col in (("hsr", OURS), ("f1", "#55a868"), ("fpr", "#8172b2")):
        ax.errorbar(lam, [p[1][metric]["mean"] for p in points],
                    yerr=[p[1][metric]["std"] for p in points], color=col, marker="o",
                    ms=4, label=f"{metric.upper()} (ours)")
        pts = [(k, v[metric]) for k, v in ref.items() if metric in v]
        if pts:
            ax.plot(*zip(*pts, strict=True), "D", color=col, mec=PAPER, mew=1.5, ms=7,
                    label=f"{metric.upper()} (paper)")
    ax.set_xlabel("lambda (w = 1 + lambda c)")
    ax.set_ylim(0, 1.05)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title("Lambda as a safety dial (LR)", fontsize=10)
    return save_png(fig, path)


def fpr_against_alpha(records: list[dict[str, Any]], path: Path) -> str:
    """The price of a guarantee: mean test FPR against alpha under conformal risk
    control, one line per weighting, one panel per model (infeasible alphas left out)."""
    models = list(dict.fromkeys(r["model"] for r in records))
    fig, axes = plt.subplots(1, len(models), figsize=(3.4 * len(models), 3.3), dpi=110,
                             sharey=True, squeeze=False)
    for ax, m in zip(axes[0], models, strict=True):
        for w in dict.fromkeys(r["weighting"] for r in records if r["model"] == m):
            pts = [(r["alpha"], r["fpr_mean"]) for r in records
                   if r["model"] == m and r["weighting"] == w and r["fpr_mean"] is not None]
            if pts:
                ax.plot(*zip(*pts, strict=True), marker="o", label=w)
        ax.set_xscale("log")
        alphas = sorted({r["alpha"] for r in records})
        ax.set_xticks(alphas, [f"{a:g}" for a in alphas])
        ax.minorticks_off()
        ax.set_title(m)
        ax.set_xlabel("guaranteed missed-cost risk alpha")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("false-positive rate (test half)")
    axes[0][-1].legend(fontsize=7)
    return save_png(fig, path)
