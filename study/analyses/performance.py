"""Sections 5.1-5.5: standard and cost-sensitive performance (Tables 1, 2), latency, and
the sensitivity to lambda and to the cost ratio.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from navfail.training.spec import RunSpec
from study import paper
from study.analyses.common import (
    APPROACH,
    CONDITION_NAMES,
    MATCHED_FPRS,
    RULE_SCHEME,
    STANDARD,
    at_fpr_on_test,
    fold_test_indices,
    lift_note,
    rule_label,
    rule_names,
    rule_rows,
    rule_specs,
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


def models_runs(ctx: Context) -> list[RunSpec]:
    """What :func:`models` reads: every model under both approaches, and every rule."""
    return [*latency_runs(ctx), *rule_specs(ctx, "sim")]


def models(ctx: Context) -> dict[str, Any]:
    """Tables 1 and 2: every model, standard (class-balanced) vs cost-sensitive (fixed),
    beside the hand rules and the trivial rows; and every model against the rules at
    matched false-alarm rates."""
    t = ctx.table("sim")
    std_m = ["f1", "auroc", "recall", "precision", "fpr"]
    cs_m = ["hsr", "cdr", "cw_f1", "missed_cost", "fpr", "hsr_lift"]
    rows1, rows2, facts = [], [], {}
    run = None
    matched_rows, matched = [], {}
    at_m = [f"hsr@{f:g}" for f in MATCHED_FPRS]

    def matched_row(labels: dict, r) -> dict[str, list[float]]:
        per = {f: [m["hsr"] for m in at_fpr_on_test(r, t, f)] for f in MATCHED_FPRS}
        auroc = [m["auroc"] for m in r.fold_metrics(t)]
        matched_rows.append(row(labels, {
            **{f"hsr@{f:g}": cell(np.mean(v), None, np.std(v)) for f, v in per.items()},
            "auroc": cell(np.mean(auroc), None, np.std(auroc))}))
        return {f"{f:g}": v for f, v in per.items()}

    cont, n_boot = {}, int(ctx.analysis["paired"]["n_boot"])
    for m in ctx.analysis["models"]["models"]:
        runs = {}
        for a, scheme in APPROACH.items():
            run = runs[a] = ctx.run("sim", m, scheme)
            s = run.summary(t)
            rows1.append(row({"model": m, "approach": a},
                             summary_cells(s, std_m, paper.TABLE1.get((m, a)))))
            rows2.append(row({"model": m, "approach": a},
                             summary_cells(s, cs_m, paper.TABLE2.get((m, a)))))
            facts[f"{m}/{a}"] = {k: s[k]["mean"] for k in s}
            matched[f"{m}/{a}"] = matched_row({"model": m, "approach": a}, run)
        cont[m] = at_method_fpr(t, runs["cost_sensitive"], runs["standard"], n_boot=n_boot,
                                seed=ctx.seed, calibrated=False)
    folds = fold_test_indices(run)

    def rule_labels(n: str) -> dict:
        return {"model": rule_label(ctx, n), "approach": "-"}

    rule_facts: dict = {}
    for rows_, mets in ((rows1, std_m), (rows2, cs_m)):
        got, rule_facts = rule_rows(ctx, "sim", mets, rule_labels)
        rows_ += got
        rows_ += trivial_rows(t, folds, mets, lambda n: {"model": CONDITION_NAMES[n],
                                                          "approach": "-"})
    rules = {}
    for n in rule_names(ctx):
        rules[n] = matched_row(rule_labels(n), ctx.run("sim", n, RULE_SCHEME))
    return {"tables": {
        "table1": table("Table 1: standard metrics (episode-level GroupKFold)",
                        ["model", "approach"], std_m, rows1,
                        "std = class-balanced, cs = fixed w = 1 + 2c. The paper's Table 1 has "
                        "no FPR column (its Table 4 gives the LR's: 0.143 and 0.333). Rule "
                        "rows: hand rules at the limit they name (nothing trained; "
                        "`model=rule_*`).", data=t),
        "table2": table("Table 2: cost-sensitive metrics", ["model", "approach"], cs_m, rows2,
                        "Missed cost is per test fold. Each row runs at its own operating "
                        "point (threshold 0.5, or the rule's limit); the comparison at equal "
                        "false-alarm rates is the next table. " + lift_note(), data=t),
        "rules_matched": table(
            "Beyond the paper: learned models against the hand rules at matched "
            "false-positive rates", ["model", "approach"], [*at_m, "auroc"], matched_rows,
            "hsr@f: high-severity recall at the threshold that reaches FPR f on each test "
            "fold itself (the fold's ROC curve read at f: the rankings compared at one "
            "false-alarm rate, the same for every row). Deployable operating points, "
            "chosen on calibration episodes, are in Table 5 and the frontier table. A rule's "
            "score is monotone in its quantity, so its row is the rule at the limit that "
            "reaches f.", data=t),
        "at_method_fpr": frontier_table(
            "Beyond the paper: cost-sensitive against class-balanced training of each model, "
            "at the cost-sensitive model's own false-positive rate", ["model"],
            [({"model": m}, v) for m, v in cont.items()],
            "Here every model trains on the whole training fold (no calibration episodes), "
            "so target_fpr is the cost-sensitive model's rate on each test fold and the "
            "class-balanced threshold is read off the same fold's ROC curve: the rankings "
            "compared at one rate, not deployable thresholds (the LR's calibrated "
            "comparison is in section 6).")},
        "facts": {**facts, "rules": rule_facts, "at_method_fpr": cont,
                  "matched_hsr": {"fprs": list(MATCHED_FPRS), "models": matched,
                                  "rules": rules}}}


def latency_runs(ctx: Context) -> list[RunSpec]:
    """What :func:`latency` reads: every model under both approaches."""
    return [ctx.spec("sim", m, s) for m in ctx.analysis["models"]["models"]
            for s in APPROACH.values()]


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
        "batch-1 latency with features is `python -m benchmarks monitor`.")},
        "facts": facts}


def sensitivity_runs(ctx: Context) -> list[RunSpec]:
    """What :func:`sensitivity` reads: the lambda and cost-ratio sweeps, each ratio and the
    class-balanced model again on 80 % of the training episodes, and the baseline."""
    cfg, cal = ctx.analysis["sensitivity"], float(ctx.analysis["cal_fraction"])
    m, ratios = cfg["model"], [tuple(float(x) for x in r) for r in cfg["cost_ratios"]]
    return [*(ctx.spec("sim", m, "fixed", {"lam": float(lam)}) for lam in cfg["lambdas"]),
            *(ctx.spec("sim", m, "fixed", cost_ratio=r) for r in ratios),
            ctx.spec("sim", m, STANDARD, cal_fraction=cal),
            *(ctx.spec("sim", m, "fixed", cal_fraction=cal, cost_ratio=r) for r in ratios),
            ctx.spec("sim", m, STANDARD)]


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
    # each ratio against the class-balanced model at the ratio's own FPR
    n_boot, cal = int(ctx.analysis["paired"]["n_boot"]), float(ctx.analysis["cal_fraction"])
    cb = ctx.run("sim", cfg["model"], STANDARD, cal_fraction=cal)
    cont = {name: at_method_fpr(t, ctx.run("sim", cfg["model"], "fixed", cal_fraction=cal,
                                           cost_ratio=tuple(float(x) for x in r)),
                                cb, n_boot=n_boot, seed=ctx.seed)
            for name, r in zip((f["ratio"] for f in ratio_facts), cfg["cost_ratios"],
                               strict=True)}
    base_run = ctx.run("sim", cfg["model"], STANDARD)
    base = base_run.summary(t)
    ratio_rows.append(row({"costs": "class-balanced (baseline)"},
                          summary_cells(base, shown, paper.TABLE2[("lr", "standard")])))
    for key, rows_ in (("lambda", lam_rows), ("costs", ratio_rows)):
        rows_ += trivial_rows(t, fold_test_indices(base_run), shown,
                              lambda n, key=key: {key: CONDITION_NAMES[n]})
    return {"tables": {
        "lambda": table("Section 5.5: lambda sweep (LR, fixed w = 1 + lambda c)", ["lambda"],
                        shown, lam_rows, "The paper gives the end points only. " + lift_note(),
                        data=t),
        "cost_ratio": table("Section 5.5: cost ratio of the weights (LR, lambda 2); metrics "
                            "always use the label costs 1:5:25", ["costs"], shown, ratio_rows,
                            lift_note(), data=t),
        "cost_ratio_at_method_fpr": frontier_table(
            "Beyond the paper: each cost ratio against class-balanced training at the "
            "ratio's own false-positive rate (LR, lambda 2)", ["costs"],
            [({"costs": k}, v) for k, v in cont.items()],
            "Both LRs train on 80 % of each training fold's episodes, as in Table 5.")},
        "facts": {"lambda": lam_facts, "cost_ratio": ratio_facts, "at_method_fpr": cont,
                  "baseline_hsr": base["hsr"]["mean"]}}
