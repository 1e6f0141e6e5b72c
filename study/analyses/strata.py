"""Sections 5.10, 5.11 and 6.4 (Tables 8 and 9): risk-stratified terciles, the
collision-inclusive evaluation and the feature importance.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from navfail.data.splits import fold_indices
from navfail.metrics.evaluation import evaluate
from navfail.training.spec import RunSpec
from study import paper
from study.analyses.common import (
    APPROACH,
    CONDITION_NAMES,
    fold_test_indices,
    lift_note,
    trivial_rows,
)
from study.analyses.context import Context
from study.analyses.frontier import at_method_fpr, frontier_table
from study.analyses.tables import (
    cell,
    row,
    summary_cells,
    table,
)

STRATA = {"proximity": "P", "velocity": "V", "sensing": "U_raw"}


def strata_runs(ctx: Context) -> list[RunSpec]:
    """What :func:`strata` reads: the fixed and the adaptive LR."""
    return [ctx.spec("sim", "lr", "fixed"), ctx.spec("sim", "lr", "adaptive")]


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
                met[name] = evaluate(p, t.target[i], t.cost[i], levels=t.levels)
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


def collision_runs(ctx: Context) -> list[RunSpec]:
    """What :func:`collision` reads: the model under three weightings, on every training
    episode and on 80 % of them."""
    model, cal = ctx.analysis["collision"]["model"], float(ctx.analysis["cal_fraction"])
    conds = ("class_balanced", "fixed", "adaptive")
    return [*(ctx.spec("sim_collision", model, c) for c in conds),
            *(ctx.spec("sim_collision", model, c, cal_fraction=cal) for c in conds)]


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
    n25 = int((t.cost >= t.levels.collision).sum())
    facts["n_collision_windows"] = n25
    # fixed and adaptive against class-balanced at their own FPR, on collisions and on
    # every high-severity window
    cal, n_boot = float(ctx.analysis["cal_fraction"]), int(ctx.analysis["paired"]["n_boot"])
    cb = ctx.run("sim_collision", model, "class_balanced", cal_fraction=cal)
    cont = {f"{c}/{sev}": at_method_fpr(t, ctx.run("sim_collision", model, c,
                                                   cal_fraction=cal), cb,
                                        n_boot=n_boot, seed=ctx.seed, severity=sev)
            for c in ("fixed", "adaptive") for sev in ("collision", "high_severity")}
    facts["at_method_fpr"] = cont
    return {"tables": {
        "table9": table(
            f"Table 9: collision-inclusive evaluation ({model.upper()}, {len(t):,} windows, "
            f"{n25:,} cost-25)", ["method"], mets, rows,
            "Collision recall is recall on cost-25 windows; missed costs are per test fold. "
            + lift_note(), data=t),
        "at_method_fpr": frontier_table(
            "Beyond the paper: fixed and adaptive weighting against class-balanced "
            f"training at their own false-positive rate ({model.upper()}, "
            "collision-inclusive data)", ["method", "recall_of"],
            [({"method": CONDITION_NAMES[k.split("/")[0]],
               "recall_of": "collisions" if k.endswith("/collision") else "high severity"}, v)
             for k, v in cont.items()],
            "All three models train on 80 % of each training fold's episodes, as in "
            "Table 5.")},
        "facts": facts}


def importance_runs(ctx: Context) -> list[RunSpec]:
    """What :func:`importance` reads: the tree models under both approaches."""
    return [ctx.spec("sim", m, s) for m in ("rf", "xgb")
            if m in ctx.analysis["models"]["models"] for s in APPROACH.values()]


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
