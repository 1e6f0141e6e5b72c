"""Sections 5.7 and 4.4 (Tables 4 and 5): the five-condition ablation, the comparison at
matched false-positive rates and the class-balanced safety frontier.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from navfail.calibration import threshold_for_fpr, threshold_max_cw_f1
from navfail.data.table import FeatureTable
from navfail.metrics.evaluation import aggregate, evaluate
from navfail.training.runs import CVRun
from navfail.training.spec import RunSpec
from study import paper
from study.analyses.common import (
    CONDITION_NAMES,
    CONDITIONS,
    RULE_SCHEME,
    STANDARD,
    fold_test_indices,
    lift_note,
    rule_label,
    rule_names,
    trivial_rows,
)
from study.analyses.context import Context
from study.analyses.frontier import at_method_fpr, frontier_table
from study.analyses.tables import (
    LIFT,
    row,
    summary_cells,
    table,
)


def nested_spec(ctx: Context, scheme: str, model: str = "lr") -> RunSpec:
    """``model`` under ``scheme`` on 80 % of each training fold's episodes (the rest
    calibrate)."""
    return ctx.spec("sim", model, scheme, cal_fraction=float(ctx.analysis["cal_fraction"]))


def _nested(ctx: Context, scheme: str, model: str = "lr") -> CVRun:
    return ctx.run("sim", model, scheme, cal_fraction=float(ctx.analysis["cal_fraction"]))


def threshold_moving_metrics(ctx: Context, t: FeatureTable) -> list[dict[str, float]]:
    """Class-balanced LR trained on the fit partition; threshold maximising CW-F1 on the
    calibration episodes, frozen, then applied to the test fold."""
    out = []
    for f in _nested(ctx, STANDARD).folds:
        ci, ti = f["cal_idx"], f["test_idx"]
        thr = threshold_max_cw_f1(f["cal_proba"], t.target[ci], t.cost[ci])
        out.append(evaluate(f["proba"], t.target[ti], t.cost[ti], thr,
                            t.levels) | {"threshold": thr})
    return out


def ablation_runs(ctx: Context) -> list[RunSpec]:
    """What :func:`ablation` reads: the LR under each condition (threshold-moving: the
    class-balanced LR on 80 % of the training episodes)."""
    return [nested_spec(ctx, STANDARD) if c == "threshold_moving" else ctx.spec("sim", "lr", c)
            for c in CONDITIONS]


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


def _at_calibrated_fprs(run: CVRun, t: FeatureTable, targets: list[float]
                        ) -> list[dict[str, float]]:
    """Per fold: the threshold reaching fold k's target FPR on its calibration episodes,
    frozen, then the test fold's metrics."""
    out = []
    for f, tgt in zip(run.folds, targets, strict=True):
        thr = threshold_for_fpr(f["cal_proba"], t.target[f["cal_idx"]], tgt)
        ti = f["test_idx"]
        out.append(evaluate(f["proba"], t.target[ti], t.cost[ti], thr, t.levels))
    return out


def matched_fpr_runs(ctx: Context) -> list[RunSpec]:
    """What :func:`matched_fpr` reads, every run on 80 % of the training episodes: the
    fixed and adaptive LR, each rule, and each frontier model under four weightings."""
    return [nested_spec(ctx, "fixed"), nested_spec(ctx, "adaptive"),
            *(nested_spec(ctx, RULE_SCHEME, n) for n in rule_names(ctx)),
            *(nested_spec(ctx, c, m) for m in ctx.analysis["frontier"]["models"]
              for c in ("class_balanced", "fixed", "dynamic", "adaptive"))]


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
            tgt = (evaluate(fc["cal_proba"], t.target[ci], t.cost[ci], levels=t.levels)["fpr"]
                   if target == "own" else target)
            targets.append(tgt)
            for name, r in (("fixed", fixed), ("adaptive", adapt)):
                f = r.folds[k]
                thr = threshold_for_fpr(f["cal_proba"], t.target[f["cal_idx"]], tgt)
                ti = f["test_idx"]
                per[name].append(evaluate(f["proba"], t.target[ti], t.cost[ti], thr, t.levels))
        label = (f"fixed LR's own ({np.mean(targets):.3f})" if target == "own"
                 else f"{target:.3f}")
        fact = {"target_fpr": float(np.mean(targets))}
        for name in ("fixed", "adaptive"):
            s = aggregate(per[name])
            rows.append(row({"target_fpr": label, "method": CONDITION_NAMES[name]},
                            summary_cells(s, mets, paper.TABLE5[name])))
            fact[name] = {k: s[k]["mean"] for k in s}
        fact["rules"] = {}
        for name in rule_names(ctx):  # each rule at the same per-fold target FPRs
            s = aggregate(_at_calibrated_fprs(_nested(ctx, RULE_SCHEME, name), t, targets))
            rows.append(row({"target_fpr": label, "method": rule_label(ctx, name)},
                            summary_cells(s, mets)))
            fact["rules"][name] = {k: s[k]["mean"] for k in s}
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
                    pf.append(evaluate(f["proba"], t.target[ti], t.cost[ti], thr, t.levels))
                s = aggregate(pf)
                fr_rows.append(row({"model": m, "condition": CONDITION_NAMES[c],
                                    "target_fpr": f"{tgt:g}"},
                                   summary_cells(s, ["hsr", "fpr", "missed_cost", "cw_f1",
                                                     LIFT])))
                frontier[f"{m}/{c}/{tgt:g}"] = {k: s[k]["mean"] for k in s}
    for name in rule_names(ctx):
        r = _nested(ctx, RULE_SCHEME, name)
        for tgt in ctx.analysis["frontier"]["fprs"]:
            s = aggregate(_at_calibrated_fprs(r, t, [float(tgt)] * len(r.folds)))
            fr_rows.append(row({"model": "-", "condition": rule_label(ctx, name),
                                "target_fpr": f"{tgt:g}"},
                               summary_cells(s, ["hsr", "fpr", "missed_cost", "cw_f1",
                                                 LIFT])))
            frontier[f"{name}/{RULE_SCHEME}/{tgt:g}"] = {k: s[k]["mean"] for k in s}
    facts["frontier"] = frontier
    # the continuous frontier: each weighting against class-balanced at its own FPR
    n_boot = int(ctx.analysis["paired"]["n_boot"])
    cb = _nested(ctx, STANDARD)
    cont = {c: at_method_fpr(t, _nested(ctx, c), cb, n_boot=n_boot, seed=ctx.seed)
            for c in ("fixed", "dynamic", "adaptive")}
    facts["at_method_fpr"] = cont
    return {"tables": {
        "at_method_fpr": frontier_table(
            "Beyond the paper: each weighting against class-balanced training at the "
            "weighting's own false-positive rate (LR)", ["method"],
            [({"method": CONDITION_NAMES[c]}, v) for c, v in cont.items()],
            "Both LRs train on 80 % of each training fold's episodes, as in Table 5."),
        "table5": table("Table 5: matched FPR, nested calibration", ["target_fpr", "method"],
                        mets, rows,
                        "Both LRs train on 80 % of each training fold's episodes; each "
                        "method's threshold is the one reaching the target FPR on the other "
                        "20 % (calibration episodes), frozen, then applied once to the test "
                        "fold. Target 'own' is the fixed LR's FPR at threshold 0.5 on the "
                        "calibration episodes (the paper's procedure); since our fixed LR "
                        "runs far more conservatively than the paper's, the rows at the "
                        "paper's own operating point (0.333) are the like-for-like "
                        "comparison. Rule rows: each hand rule with the limit that reaches the "
                        "same target FPR on the same calibration episodes.", data=t),
        "frontier": table("Beyond the paper: HSR at fixed false-positive rates (thresholds "
                          "chosen on calibration episodes)", ["model", "condition",
                                                              "target_fpr"],
                          ["hsr", "fpr", "missed_cost", "cw_f1", "hsr_lift"], fr_rows,
                          "Methods compared where their false-alarm rates match. fpr is the "
                          "rate reached on the test fold. " + lift_note(), data=t)},
        "facts": facts}
