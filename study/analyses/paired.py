"""Sections 5.8 and 5.9 (Tables 6 and 7): paired fold-level differences with an
episode bootstrap, and the robustness to the context coefficients.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy import stats

from navfail.data.table import FeatureTable
from navfail.metrics.functional import episode_sums, paired_episode_bootstrap
from navfail.training.runs import CVRun
from navfail.training.spec import RunSpec
from study import paper
from study.analyses.common import (
    CONDITION_NAMES,
    fold_test_indices,
    lift_note,
    trivial_rows,
)
from study.analyses.context import Context
from study.analyses.tables import (
    LIFT,
    cell,
    row,
    summary_cells,
    table,
)


def _pooled_episode_bootstrap(t: FeatureTable, a: CVRun, b: CVRun, n_boot: int, seed: int,
                              n_folds: int, threshold: float = 0.5
                              ) -> dict[str, dict[str, float]]:
    """95 % interval of (b - a) for HSR, FPR and missed cost per fold, resampling test
    episodes with replacement (:func:`navfail.metrics.functional.paired_episode_bootstrap`
    over the pooled out-of-fold predictions)."""
    pa, idx = a.pooled()
    pb, idx_b = b.pooled()
    order_a, order_b = np.argsort(idx), np.argsort(idx_b)
    pa, pb, idx = pa[order_a], pb[order_b], idx[order_a]
    y, c, g = t.target[idx].astype(np.int64), t.cost[idx].astype(np.float64), t.group[idx]
    sa, sb = (episode_sums(p, y, c, g, threshold=threshold) for p in (pa, pb))
    out = paired_episode_bootstrap(sa, sb, n_boot=n_boot, seed=seed)
    out["missed_cost"] = {k: v / n_folds for k, v in out["missed_cost"].items()}
    return out


def paired_runs(ctx: Context) -> list[RunSpec]:
    """What :func:`paired` reads: the fixed and the adaptive LR."""
    return [ctx.spec("sim", "lr", "fixed"), ctx.spec("sim", "lr", "adaptive")]


def paired(ctx: Context) -> dict[str, Any]:
    """Table 6: adaptive - fixed per fold, with a bootstrap interval and paired tests."""
    t = ctx.table("sim")
    mets = ["hsr", "cdr", "missed_cost", "fpr"]
    fx, ad = ctx.run("sim", "lr", "fixed"), ctx.run("sim", "lr", "adaptive")
    mf, ma = fx.fold_metrics(t), ad.fold_metrics(t)
    rows, deltas = [], {m: [] for m in mets}
    for k in range(ctx.n_folds):
        cells = {}
        for m in mets:
            d = ma[k][m] - mf[k][m]
            deltas[m].append(d)
            cells[m] = cell(d, paper.TABLE6.get(k, {}).get(m))
        rows.append(row({"fold": k}, cells))
    boot = _pooled_episode_bootstrap(t, fx, ad, int(ctx.analysis["paired"]["n_boot"]),
                                     ctx.seed, ctx.n_folds)
    unc_rows, facts = [], {"deltas": deltas, "bootstrap": boot}
    for m in ("hsr", "missed_cost", "fpr"):
        d = np.array(deltas[m])
        tt = stats.ttest_rel(np.array([x[m] for x in ma]), np.array([x[m] for x in mf]))
        wx = stats.wilcoxon(d) if np.any(d != 0) else None
        better = int((d < 0).sum()) if m == "missed_cost" else int((d > 0).sum())
        facts[m] = {"mean": float(d.mean()), "t_p": float(tt.pvalue),
                    "wilcoxon_p": float(wx.pvalue) if wx is not None else 1.0,
                    "folds_in_paper_direction": better if m != "fpr" else int((d > 0).sum())}
        ref = float(np.mean([paper.TABLE6[k][m] for k in paper.TABLE6]))
        unc_rows.append(row({"difference": f"adaptive - fixed: {m}"}, {
            "mean_over_folds": cell(d.mean(), ref, d.std()),
            "bootstrap_point": cell(boot[m]["diff"]),
            "ci95_lo": cell(boot[m]["lo"]), "ci95_hi": cell(boot[m]["hi"]),
            "paired_t_p": cell(tt.pvalue),
            "wilcoxon_p": cell(facts[m]["wilcoxon_p"]),
            "folds_same_sign_as_paper": cell(facts[m]["folds_in_paper_direction"], 5)}))
    return {"tables": {
        "table6": table("Table 6: paired fold-level differences (adaptive - fixed, LR)",
                        ["fold"], mets, rows, data=t),
        "uncertainty": table(
            "Beyond the paper: uncertainty of the headline differences", ["difference"],
            ["mean_over_folds", "bootstrap_point", "ci95_lo", "ci95_hi", "paired_t_p",
             "wilcoxon_p", "folds_same_sign_as_paper"], unc_rows,
            f"95 % interval from {ctx.analysis['paired']['n_boot']} bootstrap resamples of "
            "the test episodes (pooled over the five folds; missed cost per fold). Paired t "
            "and Wilcoxon signed-rank tests across the five folds (with 5 folds the smallest "
            "two-sided Wilcoxon p is 0.0625). The paper column of mean_over_folds is the mean "
            "of its Table 6.")},
        "facts": facts}


def robustness_runs(ctx: Context) -> list[RunSpec]:
    """What :func:`robustness` reads: the adaptive LR at each coefficient scale."""
    return [ctx.spec("sim", "lr", "adaptive", {"coef_scale": float(sc)})
            for sc in ctx.analysis["robustness"]["scales"]]


def robustness(ctx: Context) -> dict[str, Any]:
    """Table 7: adaptive LR with every context coefficient scaled."""
    t = ctx.table("sim")
    mets = ["hsr", "cdr", "missed_cost", "fpr", "f1", LIFT]
    rows, facts = [], []
    for sc in ctx.analysis["robustness"]["scales"]:
        run = ctx.run("sim", "lr", "adaptive", {"coef_scale": float(sc)})
        s = run.summary(t)
        rows.append(row({"scale": f"{float(sc):g}x"},
                        summary_cells(s, mets, paper.TABLE7.get(float(sc)))))
        facts.append({"scale": float(sc), **{k: s[k]["mean"] for k in mets if k != LIFT}})
    rows += trivial_rows(t, fold_test_indices(run), mets, lambda n: {"scale": CONDITION_NAMES[n]})
    return {"tables": {"table7": table("Table 7: coefficient robustness (adaptive LR)",
                                       ["scale"], mets, rows,
                                       "The paper omits 0.75x and 1.25x. " + lift_note(),
                                       data=t)},
            "facts": {"scales": facts}}
