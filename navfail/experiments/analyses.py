"""The paper's analyses (sections 5.1-5.11, 6.4), each a function of a :class:`Context`.

Every analysis returns a result dict: ``tables`` (name -> table, see
:func:`table`), optional ``figures`` (file names written into ``ctx.fig_dir``)
and ``facts`` (plain numbers the verdicts read). Cells carry our value, its
spread over folds and the paper's value, so the report can print all three and
the difference. Cross-validations go through :func:`navfail.experiments.runs.cv_predictions`
and are shared between analyses through its cache.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf
from scipy import stats

from navfail import paper
from navfail.calibration import threshold_for_fpr, threshold_max_cw_f1
from navfail.data.splits import fold_indices
from navfail.data.table import FeatureTable
from navfail.experiments.guarantees import guarantee_result, guarantees
from navfail.experiments.results import (
    LIFT,
    Context,
    cell,
    composition,
    opt_float,
    row,
    summary_cells,
    table,
)
from navfail.experiments.runs import CVRun
from navfail.files import copy_file
from navfail.metrics.evaluation import aggregate, evaluate

STD, CS = "class_balanced", "fixed"
APPROACH = {"std": STD, "cs": CS}
CONDITIONS = ("class_balanced", "threshold_moving", "fixed", "dynamic", "adaptive")
CONDITION_NAMES = {"class_balanced": "Class-bal.", "threshold_moving": "Thresh-move",
                   "fixed": "Fixed cons.", "dynamic": "Dyn. only", "adaptive": "Dyn.+adapt.",
                   "all_positive": "trivial: all positive",
                   "all_negative": "trivial: all negative"}


def trivial_rows(t: FeatureTable, folds: list[np.ndarray], metrics: list[str],
                 labels: Callable[[str], dict]) -> list[dict]:
    """Predict-all-positive and predict-all-negative over the same test folds."""
    out = []
    for name, value in (("all_positive", 1.0), ("all_negative", 0.0)):
        per = [evaluate(np.full(len(i), value), t.target[i], t.cost[i]) for i in folds]
        out.append(row(labels(name), summary_cells(aggregate(per), metrics)))
    return out


def fold_test_indices(run: CVRun) -> list[np.ndarray]:
    return [f["test_idx"] for f in run.folds]


def lift_note() -> str:
    return ("`hsr_lift` = HSR - FPR: what a method detects beyond a rule that alerts at "
            "random on the same share of windows (which reaches HSR = FPR, the line between "
            "the two trivial rows). A lift near 0 is no better than trivial.")


# ---------------------------------------------------------------- 1, 2: models, latency


def models(ctx: Context) -> dict[str, Any]:
    """Tables 1 and 2: every model, standard (class-balanced) vs cost-sensitive (fixed)."""
    t = ctx.table("sim")
    std_m = ["f1", "auroc", "recall", "precision", "fpr"]
    cs_m = ["hsr", "cdr", "cw_f1", "missed_cost", "fpr", "hsr_lift"]
    rows1, rows2, facts = [], [], {}
    run = None
    for m in ctx.analysis["models"]["models"]:
        for a, scheme in APPROACH.items():
            run = ctx.run("sim", m, scheme)
            s = run.summary(t)
            rows1.append(row({"model": m, "approach": a},
                             summary_cells(s, std_m, paper.TABLE1.get((m, a)))))
            rows2.append(row({"model": m, "approach": a},
                             summary_cells(s, cs_m, paper.TABLE2.get((m, a)))))
            facts[f"{m}/{a}"] = {k: s[k]["mean"] for k in s}
    folds = fold_test_indices(run)
    rows1 += trivial_rows(t, folds, std_m, lambda n: {"model": CONDITION_NAMES[n],
                                                       "approach": "-"})
    rows2 += trivial_rows(t, folds, cs_m, lambda n: {"model": CONDITION_NAMES[n],
                                                      "approach": "-"})
    return {"tables": {
        "table1": table("Table 1: standard metrics (episode-level GroupKFold)",
                        ["model", "approach"], std_m, rows1,
                        "std = class-balanced, cs = fixed w = 1 + 2c. The paper's Table 1 has "
                        "no FPR column (its Table 4 gives the LR's: 0.143 and 0.333).",
                        data=t),
        "table2": table("Table 2: cost-sensitive metrics", ["model", "approach"], cs_m, rows2,
                        "Missed cost is per test fold. " + lift_note(), data=t)},
        "facts": facts}


def latency(ctx: Context) -> dict[str, Any]:
    """Section 5.4: batch inference time per sample, measured while scoring each test fold."""
    rows, facts = [], {}
    for m in ctx.analysis["models"]["models"]:
        for a, scheme in APPROACH.items():
            run = ctx.run("sim", m, scheme)
            per = [1000.0 * s["predict"] / max(s["n_test"], 1) for s in run.seconds]
            fit = [s["fit"] for s in run.seconds]
            rows.append(row({"model": m, "approach": a}, {
                "ms_per_sample": cell(np.mean(per), paper.LATENCY_MS.get(m), np.std(per)),
                "fit_s_per_fold": cell(np.mean(fit), None, np.std(fit))}))
            facts[f"{m}/{a}"] = float(np.mean(per))
    return {"tables": {"latency": table(
        "Section 5.4: inference time per sample (ms, whole test fold in one batch)",
        ["model", "approach"], ["ms_per_sample", "fit_s_per_fold"], rows,
        "The paper gives upper bounds ('below'). Timed on the machine that ran the "
        "reproduction, feature extraction excluded as in the paper; the exported monitor's "
        "batch-1 latency with features is `python scripts/bench.py monitor`.")},
        "facts": facts}


# ---------------------------------------------------------------- 3: lambda and cost ratio


def sensitivity(ctx: Context) -> dict[str, Any]:
    """Section 5.5: lambda 0..4 (fixed weighting, LR) and the cost ratio."""
    t = ctx.table("sim")
    cfg = ctx.analysis["sensitivity"]
    mets = ["hsr", "f1", "fpr", "cdr", "missed_cost"]
    shown = [*mets, "hsr_lift"]
    lam_rows, lam_facts = [], []
    for lam in cfg["lambdas"]:
        s = ctx.run("sim", cfg["model"], "fixed", {"lam": float(lam)}).summary(t)
        lam_rows.append(row({"lambda": f"{float(lam):g}"},
                            summary_cells(s, shown, paper.LAMBDA_SWEEP.get(float(lam)))))
        lam_facts.append({"lambda": float(lam), **{k: s[k]["mean"] for k in mets}})
    ratio_rows, ratio_facts = [], []
    for r in cfg["cost_ratios"]:
        r = tuple(float(x) for x in r)
        s = ctx.run("sim", cfg["model"], "fixed", cost_ratio=r).summary(t)
        name = ":".join(f"{x:g}" for x in (1.0, *r[1:])) if r[0] == 1 else str(r)
        ratio_rows.append(row({"costs": name}, summary_cells(
            s, shown, paper.COST_RATIO.get(tuple(int(x) for x in r)))))
        ratio_facts.append({"ratio": name, **{k: s[k]["mean"] for k in mets}})
    base_run = ctx.run("sim", cfg["model"], STD)
    base = base_run.summary(t)
    ratio_rows.append(row({"costs": "class-balanced (baseline)"},
                          summary_cells(base, shown, paper.TABLE2[("lr", "std")])))
    for key, rows_ in (("lambda", lam_rows), ("costs", ratio_rows)):
        rows_ += trivial_rows(t, fold_test_indices(base_run), shown,
                              lambda n, key=key: {key: CONDITION_NAMES[n]})
    return {"tables": {
        "lambda": table("Section 5.5: lambda sweep (LR, fixed w = 1 + lambda c)", ["lambda"],
                        shown, lam_rows, "The paper gives the end points only. " + lift_note(),
                        data=t),
        "cost_ratio": table("Section 5.5: cost ratio of the weights (LR, lambda 2); metrics "
                            "always use the label costs 1:5:25", ["costs"], shown, ratio_rows,
                            lift_note(), data=t)},
        "facts": {"lambda": lam_facts, "cost_ratio": ratio_facts,
                  "baseline_hsr": base["hsr"]["mean"]}}


# ---------------------------------------------------------------- 4: UCI


def uci(ctx: Context) -> dict[str, Any]:
    """Table 3 under the paper's stratified folds and the leak-free blocked folds."""
    t = ctx.table("uci")
    mets = ["f1", "hsr", "cdr", "cw_f1", "fpr", "hsr_lift"]
    rows, facts = [], {}
    for m in ctx.analysis["uci"]["models"]:
        for a, scheme in APPROACH.items():
            for proto in ("stratified", "blocked"):
                run = ctx.run("uci", m, scheme, protocol=proto)
                s = run.summary(t)
                ref = paper.TABLE3.get((m, a)) if proto == "stratified" else None
                rows.append(row({"model": m, "approach": a, "folds": proto},
                                summary_cells(s, mets, ref)))
                facts[f"{m}/{a}/{proto}"] = {k: s[k]["mean"] for k in s}
    for proto in ("stratified", "blocked"):
        folds = fold_test_indices(ctx.run("uci", "lr", STD, protocol=proto))
        triv = trivial_rows(t, folds, mets, lambda n, p=proto: {
            "model": CONDITION_NAMES[n], "approach": "-", "folds": p})
        rows += triv
        facts[f"all_positive/{proto}"] = {k: c["ours"] for k, c in triv[0]["cells"].items()}
    return {"tables": {"table3": table(
        "Table 3: UCI SCITOS G5 wall-following (5-fold)", ["model", "approach", "folds"],
        mets, rows,
        "The paper's folds are stratified by sample; neighbouring windows share 9 of 10 "
        "steps, so stratified folds leak. Blocked folds are contiguous in time with a "
        "15-sample gap; the paper has no values for them. " + lift_note(), data=t)},
        "facts": facts}


# ---------------------------------------------------------------- 5, 6: ablation, matched FPR


def _nested(ctx: Context, scheme: str, model: str = "lr") -> CVRun:
    return ctx.run("sim", model, scheme, cal_fraction=float(ctx.analysis["cal_fraction"]))


def threshold_moving_metrics(ctx: Context, t: FeatureTable) -> list[dict[str, float]]:
    """Class-balanced LR trained on the fit partition; threshold maximising CW-F1 on the
    calibration episodes, frozen, then applied to the test fold."""
    out = []
    for f in _nested(ctx, STD).folds:
        ci, ti = f["cal_idx"], f["test_idx"]
        thr = threshold_max_cw_f1(f["cal_proba"], t.target[ci], t.cost[ci])
        out.append(evaluate(f["proba"], t.target[ti], t.cost[ti], thr) | {"threshold": thr})
    return out


def ablation(ctx: Context) -> dict[str, Any]:
    """Table 4: the five conditions (LR)."""
    t = ctx.table("sim")
    mets = ["f1", "hsr", "cdr", "cw_f1", "fpr", "missed_cost", "hsr_lift"]
    rows, facts = [], {}
    for c in CONDITIONS:
        per = (threshold_moving_metrics(ctx, t) if c == "threshold_moving"
               else ctx.run("sim", "lr", c).fold_metrics(t))
        s = aggregate(per)
        rows.append(row({"condition": CONDITION_NAMES[c]},
                        summary_cells(s, mets, paper.TABLE4[c])))
        facts[c] = {k: s[k]["mean"] for k in s}
    rows += trivial_rows(t, fold_test_indices(ctx.run("sim", "lr", "fixed")), mets,
                         lambda n: {"condition": CONDITION_NAMES[n]})
    return {"tables": {"table4": table(
        "Table 4: ablation (LR, episode-level GroupKFold, threshold 0.5)", ["condition"], mets,
        rows, "Threshold-moving: the class-balanced LR trained on 80 % of the training "
        "episodes, its threshold set to maximise CW-F1 on the other 20 % (calibration), "
        "frozen, then applied to the test fold. " + lift_note(), data=t)},
        "facts": facts}


def matched_fpr(ctx: Context) -> dict[str, Any]:
    """Table 5 (nested calibration) and the frontier at fixed FPRs."""
    t = ctx.table("sim")
    mets = ["hsr", "cw_f1", "missed_cost", "fpr"]
    fixed, adapt = _nested(ctx, "fixed"), _nested(ctx, "adaptive")
    rows, facts = [], {}
    # "own": the fixed LR's FPR at 0.5 on each fold's calibration episodes (the paper's
    # procedure); then the paper's reported operating point, also reached on calibration
    for target in ["own", *[float(x) for x in ctx.analysis["matched_fpr"]["fprs"]]]:
        per: dict[str, list] = {"fixed": [], "adaptive": []}
        targets = []
        for k in range(ctx.n_folds):
            fc = fixed.folds[k]
            ci = fc["cal_idx"]
            tgt = (evaluate(fc["cal_proba"], t.target[ci], t.cost[ci])["fpr"]
                   if target == "own" else target)
            targets.append(tgt)
            for name, r in (("fixed", fixed), ("adaptive", adapt)):
                f = r.folds[k]
                thr = threshold_for_fpr(f["cal_proba"], t.target[f["cal_idx"]], tgt)
                ti = f["test_idx"]
                per[name].append(evaluate(f["proba"], t.target[ti], t.cost[ti], thr))
        label = (f"fixed LR's own ({np.mean(targets):.3f})" if target == "own"
                 else f"{target:.3f}")
        fact = {"target_fpr": float(np.mean(targets))}
        for name in ("fixed", "adaptive"):
            s = aggregate(per[name])
            rows.append(row({"target_fpr": label, "method": CONDITION_NAMES[name]},
                            summary_cells(s, mets, paper.TABLE5[name])))
            fact[name] = {k: s[k]["mean"] for k in s}
        fact["d_hsr"] = fact["adaptive"]["hsr"] - fact["fixed"]["hsr"]
        facts["own" if target == "own" else f"{target:g}"] = fact
    # the frontier: each condition at fixed target FPRs, thresholds from calibration
    fr_rows, frontier = [], {}
    for m in ctx.analysis["frontier"]["models"]:
        for c in ("class_balanced", "fixed", "dynamic", "adaptive"):
            r = _nested(ctx, c, m)
            for tgt in ctx.analysis["frontier"]["fprs"]:
                pf = []
                for f in r.folds:
                    thr = threshold_for_fpr(f["cal_proba"], t.target[f["cal_idx"]], tgt)
                    ti = f["test_idx"]
                    pf.append(evaluate(f["proba"], t.target[ti], t.cost[ti], thr))
                s = aggregate(pf)
                fr_rows.append(row({"model": m, "condition": CONDITION_NAMES[c],
                                    "target_fpr": f"{tgt:g}"},
                                   summary_cells(s, ["hsr", "fpr", "missed_cost", "cw_f1",
                                                     LIFT])))
                frontier[f"{m}/{c}/{tgt:g}"] = {k: s[k]["mean"] for k in s}
    facts["frontier"] = frontier
    return {"tables": {
        "table5": table("Table 5: matched FPR, nested calibration", ["target_fpr", "method"],
                        mets, rows,
                        "Both LRs train on 80 % of each training fold's episodes; each "
                        "method's threshold is the one reaching the target FPR on the other "
                        "20 % (calibration episodes), frozen, then applied once to the test "
                        "fold. Target 'own' is the fixed LR's FPR at threshold 0.5 on the "
                        "calibration episodes (the paper's procedure); since our fixed LR "
                        "runs far more conservatively than the paper's, the rows at the "
                        "paper's own operating point (0.333) are the like-for-like "
                        "comparison.", data=t),
        "frontier": table("Beyond the paper: HSR at fixed false-positive rates (thresholds "
                          "chosen on calibration episodes)", ["model", "condition",
                                                              "target_fpr"],
                          ["hsr", "fpr", "missed_cost", "cw_f1", "hsr_lift"], fr_rows,
                          "Methods compared where their false-alarm rates match. fpr is the "
                          "rate reached on the test fold. " + lift_note(), data=t)},
        "facts": facts}


# ---------------------------------------------------------------- 7: paired folds


def _pooled_episode_bootstrap(t: FeatureTable, a: CVRun, b: CVRun, n_boot: int, seed: int,
                              n_folds: int) -> dict[str, dict[str, float]]:
    """95 % interval of (b - a) for HSR, FPR and missed cost per fold, resampling test
    episodes with replacement (each episode's windows move together)."""
    pa, idx = a.pooled()
    pb, idx_b = b.pooled()
    order_a, order_b = np.argsort(idx), np.argsort(idx_b)
    pa, pb, idx = pa[order_a], pb[order_b], idx[order_a]
    y, c, g = t.target[idx].astype(np.int64), t.cost[idx].astype(np.float64), t.group[idx]
    groups, inv = np.unique(g, return_inverse=True)
    hard_a, hard_b = pa >= 0.5, pb >= 0.5
    high, neg = c >= 5, y == 0

    def per_group(w: np.ndarray) -> np.ndarray:  # sum of w over each test episode
        return np.bincount(inv, weights=w.astype(np.float64), minlength=len(groups))

    n_high, n_neg = per_group(high), per_group(neg)
    det = {k: per_group(high & h) for k, h in (("a", hard_a), ("b", hard_b))}
    fp = {k: per_group(neg & h) for k, h in (("a", hard_a), ("b", hard_b))}
    miss = {k: per_group(c * ((y == 1) & ~h)) for k, h in (("a", hard_a), ("b", hard_b))}
    rng = np.random.default_rng(seed)
    counts = rng.multinomial(len(groups), np.full(len(groups), 1 / len(groups)), size=n_boot)
    out = {}
    for name, num, den in (("hsr", det, n_high), ("fpr", fp, n_neg)):
        d = counts @ num["b"] / (counts @ den) - counts @ num["a"] / (counts @ den)
        point = num["b"].sum() / den.sum() - num["a"].sum() / den.sum()
        out[name] = {"diff": float(point), "lo": float(np.percentile(d, 2.5)),
                     "hi": float(np.percentile(d, 97.5))}
    d = (counts @ miss["b"] - counts @ miss["a"]) / n_folds
    out["missed_cost"] = {"diff": float((miss["b"].sum() - miss["a"].sum()) / n_folds),
                          "lo": float(np.percentile(d, 2.5)), "hi": float(np.percentile(d, 97.5))}
    return out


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


# ---------------------------------------------------------------- 8: coefficient robustness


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


# ---------------------------------------------------------------- 9: risk strata


STRATA = {"proximity": "P", "velocity": "V", "sensing": "U_raw"}


def strata(ctx: Context) -> dict[str, Any]:
    """Table 8: terciles of P, V and U from each training fold; fixed vs adaptive."""
    t = ctx.table("sim")
    fx, ad = ctx.run("sim", "lr", "fixed"), ctx.run("sim", "lr", "adaptive")
    rows, facts = [], {}
    train = [fold_indices(t, k, n_folds=ctx.n_folds).fit for k in range(ctx.n_folds)]
    for var, attr in STRATA.items():
        x = getattr(t, attr).astype(np.float64)
        terciles = [np.quantile(x[tr], [1 / 3, 2 / 3]) for tr in train]
        for band in ("low", "high"):
            sel = {"fixed": [], "adaptive": []}
            for k in range(ctx.n_folds):
                lo, hi = terciles[k]
                for name, r in (("fixed", fx), ("adaptive", ad)):
                    f = r.folds[k]
                    ti = f["test_idx"]
                    m = x[ti] <= lo if band == "low" else x[ti] > hi
                    sel[name].append((f["proba"][m], ti[m]))
            met = {}
            for name, parts in sel.items():
                p = np.concatenate([a for a, _ in parts])
                i = np.concatenate([b for _, b in parts])
                met[name] = evaluate(p, t.target[i], t.cost[i])
                met[name]["missed_cost"] /= ctx.n_folds
            ref = paper.TABLE8[(var, band)]
            rows.append(row({"variable": var, "band": band}, {
                "hsr_fixed": cell(met["fixed"]["hsr"], ref["hsr_fixed"]),
                "hsr_adaptive": cell(met["adaptive"]["hsr"], ref["hsr_adaptive"]),
                "d_hsr": cell(met["adaptive"]["hsr"] - met["fixed"]["hsr"],
                              ref["d_hsr"]),
                "d_missed": cell(met["adaptive"]["missed_cost"] - met["fixed"]["missed_cost"],
                                 ref["d_missed"]),
                "fpr_fixed": cell(met["fixed"]["fpr"]),
                "fpr_adaptive": cell(met["adaptive"]["fpr"])}))
            facts[f"{var}/{band}"] = {"d_hsr": met["adaptive"]["hsr"] - met["fixed"]["hsr"],
                                      "hsr_fixed": met["fixed"]["hsr"]}
    return {"tables": {"table8": table(
        "Table 8: risk-stratified comparison (terciles from each training fold)",
        ["variable", "band"], ["hsr_fixed", "hsr_adaptive", "d_hsr", "d_missed", "fpr_fixed",
                               "fpr_adaptive"], rows,
        "Low = at or below the training fold's first tercile, high = above its second. "
        "Test windows pooled over folds; d_missed is per fold. Sensing uses the raw "
        "uncertainty U (terciles do not depend on its scaling).", data=t)},
        "facts": facts}


# ---------------------------------------------------------------- 10: collisions


def collision(ctx: Context) -> dict[str, Any]:
    """Table 9 on the collision-inclusive dataset."""
    t = ctx.table("sim_collision")
    model = ctx.analysis["collision"]["model"]
    mets = ["hsr", "collision_recall", "cdr", "missed_cost", "missed_collision_cost", "fpr",
            "hsr_lift"]
    rows, facts = [], {}
    for c in ("class_balanced", "fixed", "adaptive"):
        run = ctx.run("sim_collision", model, c)
        s = run.summary(t)
        rows.append(row({"method": CONDITION_NAMES[c]},
                        summary_cells(s, mets, paper.TABLE9[c])))
        facts[c] = {k: s[k]["mean"] for k in s}
        facts.setdefault("collision_recall_std", {})[c] = s["collision_recall"]["std"]
    rows += trivial_rows(t, fold_test_indices(run), mets, lambda n: {"method": CONDITION_NAMES[n]})
    n25 = int((t.cost >= 25).sum())
    facts["n_collision_windows"] = n25
    return {"tables": {"table9": table(
        f"Table 9: collision-inclusive evaluation ({model.upper()}, {len(t):,} windows, "
        f"{n25:,} cost-25)", ["method"], mets, rows,
        "Collision recall is recall on cost-25 windows; missed costs are per test fold. "
        + lift_note(), data=t)}, "facts": facts}


# ---------------------------------------------------------------- 11: importance


def importance(ctx: Context) -> dict[str, Any]:
    """Section 6.4: tree feature importances (mean over folds)."""
    t = ctx.table("sim")
    rows, facts = [], {}
    for m in ("rf", "xgb"):
        if m not in ctx.analysis["models"]["models"]:
            continue
        for a, scheme in APPROACH.items():
            imp = np.mean([f["importance"] for f in ctx.run("sim", m, scheme).folds], axis=0)
            order = np.argsort(imp)[::-1]
            ranks = {t.feature_names[j]: r + 1 for r, j in enumerate(order)}
            facts[f"{m}/{a}"] = {"top": [t.feature_names[j] for j in order[:5]],
                                 "importance": {t.feature_names[j]: float(imp[j])
                                                for j in order},
                                 "rank": ranks}
            for j in order[:5]:
                name = t.feature_names[j]
                rows.append(row({"model": m, "approach": a, "feature": name}, {
                    "importance": cell(imp[j], paper.FEATURE_IMPORTANCE.get(name)),
                    "rank": cell(ranks[name])}))
            for name, ref in paper.FEATURE_IMPORTANCE.items():
                if ranks[name] > 5:
                    j = t.feature_names.index(name)
                    rows.append(row({"model": m, "approach": a, "feature": name},
                                    {"importance": cell(imp[j], ref),
                                     "rank": cell(ranks[name])}))
    return {"tables": {"importance": table(
        "Section 6.4: feature importance (impurity for RF, gain for XGBoost; top 5 and the "
        "paper's two)", ["model", "approach", "feature"], ["importance", "rank"], rows,
        "The paper does not say which model its importances come from.")},
        "facts": facts}


# ---------------------------------------------------------------- 12: figures


def figures(ctx: Context) -> dict[str, Any]:
    """Figure 1, Figure 2, the safety frontier and the lambda curve."""
    from navfail.report import figures as F

    ctx.fig_dir.mkdir(parents=True, exist_ok=True)
    t, tc = ctx.table("sim"), ctx.table("sim_collision")
    names = []
    ms = ctx.analysis["models"]["models"]
    fig1 = {m: {a: ctx.run("sim", m, s).summary(t) for a, s in APPROACH.items()} for m in ms}
    names.append(F.figure1(fig1, paper.TABLE1, paper.TABLE2, ctx.fig_dir / "figure1.png"))
    model = ctx.analysis["collision"]["model"]
    fig2 = {c: ctx.run("sim_collision", model, c).summary(tc)
            for c in ("class_balanced", "fixed", "adaptive")}
    names.append(F.figure2(fig2, paper.TABLE9, ctx.fig_dir / "figure2.png"))
    curves = {}
    for c in ("class_balanced", "fixed", "dynamic", "adaptive"):
        p, idx = ctx.run("sim", "lr", c).pooled()
        curves[CONDITION_NAMES[c]] = F.sweep(p, t.target[idx], t.cost[idx], ctx.n_folds)
    tm = aggregate(threshold_moving_metrics(ctx, t))
    ours_tm = {k: tm[k]["mean"] for k in ("hsr", "fpr", "missed_cost")}
    names.append(F.frontier(curves, {CONDITION_NAMES[c]: paper.TABLE4[c] for c in CONDITIONS},
                            ctx.fig_dir / "frontier.png",
                            extra={f"{CONDITION_NAMES['threshold_moving']} (ours)": ours_tm}))
    cfg = ctx.analysis["sensitivity"]
    lam = [(float(v), ctx.run("sim", cfg["model"], "fixed", {"lam": float(v)}).summary(t))
           for v in cfg["lambdas"]]
    names.append(F.lambda_curve(lam, paper.LAMBDA_SWEEP, ctx.fig_dir / "lambda.png"))
    return {"tables": {}, "figures": names, "facts": {}}


# ---------------------------------------------------------------- 13: closed loop


def closed_loop_config(cfg: dict[str, Any]) -> DictConfig:
    """The ``scripts/closed_loop.py`` config the reproduction's closed loop runs: the
    settings of ``configs/closed_loop.yaml`` with ``analyses.closed_loop`` on top."""
    base = OmegaConf.to_container(OmegaConf.load(
        Path(cfg["paths"]["root_dir"]) / "configs" / "closed_loop.yaml"), resolve=False)
    for k in ("defaults", "task_name"):
        base.pop(k, None)
    cl = dict(cfg["analyses"]["closed_loop"])
    return OmegaConf.create({**base, "data": cfg["data"]["sim_collision"],
                             "model": cfg["models"][cl.pop("model")],
                             "paths": cfg["paths"], "seed": cfg["seed"], **cl})


def closed_loop(ctx: Context) -> dict[str, Any]:
    """Beyond the paper: the closed-loop frontier (monitors at frozen operating points,
    rules, the oracle, every policy); the report shows its Pareto set."""
    from navfail.experiments.closed_loop import closed_loop_experiment

    cfg = closed_loop_config(ctx.cfg)
    out = ctx.fig_dir / "closed_loop"
    out.mkdir(parents=True, exist_ok=True)
    records = closed_loop_experiment(cfg, out)
    copy_file(out / "closed_loop.png", ctx.fig_dir / "closed_loop.png")
    import json

    verdict = json.loads((out / "closed_loop.json").read_text())["verdict"]
    trows = []
    for r in records:
        if not (r["pareto"] or r["kind"] == "none"):
            continue
        trows.append(row({"condition": r["name"], "kind": r["kind"], "policy": r["policy"]}, {
            "episodes_in_contact": cell(r["episodes_in_contact"]),
            "contacts_ci_lo": cell(r["episodes_in_contact_ci95"][0]),
            "contacts_ci_hi": cell(r["episodes_in_contact_ci95"][1]),
            "goal_rate": cell(r["goal_rate"]), "goal_ci_lo": cell(r["goal_rate_ci95"][0]),
            "goal_ci_hi": cell(r["goal_rate_ci95"][1]),
            "mean_time_to_goal_s": cell(r["mean_time_to_goal_s"]),
            "slowed_fraction": cell(r["slowed_fraction"]),
            "near_miss_steps": cell(r["near_miss_steps"])}))
    return {"tables": {"closed_loop": table(
        f"Beyond the paper: closed-loop Pareto set ({cfg.n_episodes} unseen episodes of the "
        f"collision-inclusive simulator, {len(records)} conditions)",
        ["condition", "kind", "policy"],
        ["episodes_in_contact", "contacts_ci_lo", "contacts_ci_hi", "goal_rate", "goal_ci_lo",
         "goal_ci_hi", "mean_time_to_goal_s", "slowed_fraction", "near_miss_steps"], trows,
        "No other condition has both fewer episodes in contact and a higher goal rate than a "
        "row of this table (95 % bootstrap intervals over episodes). Monitors: one "
        f"{ctx.cfg['analyses']['closed_loop']['model'].upper()} per weighting trained on fold "
        "0, thresholds chosen on its calibration episodes (false-alarm budgets) or fixed, "
        "then frozen. Rule: slow while the clearance channel is under d. Oracle: slows "
        "exactly when the nominal controller would meet a failure within the horizon (an "
        "upper bound, privileged). " + verdict["text"])},
        "figures": ["closed_loop.png"],
        "facts": {"verdict": {k: v for k, v in verdict.items() if k != "best"},
                  "baseline_contacts": records[0]["episodes_in_contact"],
                  "n_conditions": len(records)}}


# ---------------------------------------------------------------- 14, 15: the simulator


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(out.get(k) or {}, v) if isinstance(v, dict) else v
    return out


def _variant(ctx: Context, name: str, over: dict[str, Any]) -> str:
    """Register the primary data config with ``over`` applied, as data key ``name``."""
    key = f"sim[{name}]"
    ctx.derived_data[key] = _merge(ctx.cfg["data"]["sim"], over)
    return key


def _headline(ctx: Context, key: str, weightings: list[str], tree: str
              ) -> dict[str, dict[str, float]]:
    """LR under each weighting and the tree model (class-balanced) on data ``key``."""
    t = ctx.table(key)
    out = {}
    for w in weightings:
        out[f"lr/{w}"] = {k: v["mean"] for k, v in ctx.run(key, "lr", w).summary(t).items()}
    out[f"{tree}/class_balanced"] = {k: v["mean"] for k, v in
                                     ctx.run(key, tree, STD).summary(t).items()}
    out["composition"] = composition(t)
    return out


def scenarios(ctx: Context) -> dict[str, Any]:
    """How the headline results depend on the simulator: the default over several layout
    seeds (mean +/- std over seeds), then per-episode maps and beam-only sensing."""
    a = ctx.analysis["scenarios"]
    ws, tree = list(a["weightings"]), str(a["tree_model"])
    mets = ["auroc", "hsr", "fpr", "hsr_lift", "missed_cost"]
    per_seed = {ls: _headline(ctx, _variant(ctx, f"layout_seed={ls}", {"layout_seed": ls}),
                              ws, tree) for ls in a["layout_seeds"]}
    variants = {"default": per_seed}
    for name, over in (a.get("variants") or {}).items():
        variants[name] = {0: _headline(ctx, _variant(ctx, name, over), ws, tree)}
    rows, facts = [], {}
    for vname, by_seed in variants.items():
        facts[vname] = {}
        for cond in [*(f"lr/{w}" for w in ws), f"{tree}/class_balanced"]:
            vals = {m: [by_seed[s][cond][m] for s in by_seed] for m in
                    ("auroc", "hsr", "fpr", "missed_cost")}
            vals["hsr_lift"] = [h - f for h, f in zip(vals["hsr"], vals["fpr"], strict=True)]
            many = len(by_seed) > 1
            cells = {m: cell(float(np.mean(v)), None, float(np.std(v)) if many else None)
                     for m, v in vals.items()}
            model, w = cond.split("/")
            ref = (paper.TABLE4.get(w) if model == "lr" else None) or {}
            for m in ("hsr", "fpr", "missed_cost"):
                cells[m]["paper"] = opt_float(ref.get(m))
            if model == "lr" and w == STD:
                cells["auroc"]["paper"] = opt_float(paper.TABLE1[("lr", "std")]["auroc"])
            if model == tree:
                cells["auroc"]["paper"] = opt_float((paper.TABLE1.get((tree, "std")) or {})
                                             .get("auroc"))
            rows.append(row({"simulator": vname, "layout_seeds": len(by_seed), "model": model,
                             "weighting": w}, {m: cells[m] for m in mets}))
            facts[vname][cond] = {m: float(np.mean(v)) for m, v in vals.items()}
        comp = [by_seed[s]["composition"] for s in by_seed]
        facts[vname]["composition"] = {k: float(np.mean([c[k] for c in comp]))
                                       for k in comp[0]}
    comp_rows = [row({"simulator": v, "layout_seeds": len(variants[v])},
                     {k: cell(facts[v]["composition"][k]) for k in
                      ("normal", "path_deviation", "near_miss", "collision")})
                 for v in variants]
    return {"tables": {
        "headline": table("How the headline results depend on the simulator (LR ablation "
                          "conditions and the class-balanced tree model, threshold 0.5)",
                          ["simulator", "layout_seeds", "model", "weighting"], mets, rows,
                          "default: shared maps and the clearance channel (sensing "
                          "'paper'), mean +/- std over the layout seeds; the other rows "
                          "change one or two settings of the default at layout seed 0 "
                          "(configs/reproduce.yaml, analyses.scenarios.variants). The "
                          "paper's values are its Table 4 (LR) and Table 1 (AUROC). "
                          + lift_note()),
        "composition": table("Sample composition (windows after majority subsampling, "
                             "by worst severity ahead; mean over layout seeds)",
                             ["simulator", "layout_seeds"],
                             ["normal", "path_deviation", "near_miss", "collision"],
                             comp_rows, "The paper: 30,000 normal and 23,088 failure windows "
                             "(11,584 path deviation, 11,495 near-miss, section 4.1).")},
        "facts": facts}


def unseen_maps(ctx: Context) -> dict[str, Any]:
    """Beyond the paper: folds grouped by map (``layout_kfold``), so no test map is seen in
    training, beside the episode-level folds on the same data."""
    a = ctx.analysis["unseen_maps"]
    t = ctx.table("sim")
    mets = ["auroc", "hsr", "fpr", "hsr_lift", "missed_cost"]
    rows, facts = [], {}
    for m in a["models"]:
        for w in a["weightings"]:
            for proto in ("group_kfold", "layout_kfold"):
                s = ctx.run("sim", m, w, protocol=proto).summary(t)
                rows.append(row({"model": m, "weighting": w, "protocol": proto},
                                summary_cells(s, mets)))
                facts[f"{m}/{w}/{proto}"] = {k: s[k]["mean"] for k in s}
    return {"tables": {"unseen_maps": table(
        "Unseen maps: episode-level folds against folds grouped by map (layout_kfold)",
        ["model", "weighting", "protocol"], mets, rows,
        f"{t.info.get('layouts', {}).get('distinct', '?')} shared maps; layout_kfold puts "
        "every episode of a map in the same fold (and holds out whole maps for "
        "calibration and validation), so a test map was never seen in training. "
        + lift_note(), data=t)},
        "facts": facts}


def logs(ctx: Context) -> dict[str, Any]:
    """Beyond the paper, on your own episode logs (``data.logs.path``): every configured
    model under every weighting with the trivial rows, and conformal risk control
    checked on the log's episodes, as the simulator's Tables 1-2 and section 16."""
    cfg = ctx.analysis["logs"]
    t = ctx.table("logs")
    metrics = ["hsr", "cdr", "cw_f1", "fpr", "missed_cost", "auroc", "hsr_lift"]
    rows, facts, run = [], {}, None
    for m in cfg["models"]:
        for w in cfg["weightings"]:
            run = ctx.run("logs", m, w)
            s = run.summary(t)
            rows.append(row({"model": m, "weighting": w}, summary_cells(s, metrics)))
            facts[f"{m}/{w}"] = {k: s[k]["mean"] for k in s}
    rows += trivial_rows(t, fold_test_indices(run), metrics,
                         lambda n: {"model": CONDITION_NAMES[n], "weighting": "-"})
    files = ", ".join(Path(f).name for f in t.info.get("files", []))
    res = guarantee_result(ctx, "logs", [{"model": m, "weightings": list(cfg["weightings"])}
                                         for m in cfg["models"]], cfg["guarantees"],
                           title="Your logs: ")
    res["tables"] = {"models": table(
        f"Your logs ({files}; {t.info.get('episodes', '?')} episodes): every model and "
        "weighting (episode-level GroupKFold)", ["model", "weighting"], metrics, rows,
        "Missed cost is per test fold. " + lift_note(), data=t), **res["tables"]}
    res["facts"] = {"runs": facts, **res["facts"]}
    return res


ANALYSES: dict[str, Callable[[Context], dict[str, Any]]] = {
    "models": models, "latency": latency, "sensitivity": sensitivity, "uci": uci,
    "ablation": ablation, "matched_fpr": matched_fpr, "paired": paired,
    "robustness": robustness, "strata": strata, "collision": collision,
    "importance": importance, "figures": figures, "closed_loop": closed_loop,
    "scenarios": scenarios, "unseen_maps": unseen_maps, "guarantees": guarantees,
    "logs": logs,
}


def run_analysis(name: str, ctx: Context) -> dict[str, Any]:
    """Run one analysis, timing it."""
    t0 = time.perf_counter()
    out = ANALYSES[name](ctx)
    out["seconds"] = time.perf_counter() - t0
    out["cv_seconds"] = sum(ctx.cv_seconds.values())
    return out
