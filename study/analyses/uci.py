"""Section 5.6 (Table 3): the real SCITOS G5 wall-following robot, on the paper's
stratified folds and on leak-free blocked folds.
"""

from __future__ import annotations

from typing import Any

from navfail.training.spec import RunSpec
from study import paper
from study.analyses.common import (
    APPROACH,
    CONDITION_NAMES,
    STANDARD,
    fold_test_indices,
    lift_note,
    trivial_rows,
)
from study.analyses.context import Context
from study.analyses.tables import (
    row,
    summary_cells,
    table,
)


def uci_runs(ctx: Context) -> list[RunSpec]:
    """What :func:`uci` reads: each model under both approaches and both fold schemes,
    and the class-balanced LR (its folds for the trivial rows)."""
    protos = ("stratified", "blocked")
    return [*(ctx.spec("uci", m, s, protocol=p) for m in ctx.analysis["uci"]["models"]
              for s in APPROACH.values() for p in protos),
            *(ctx.spec("uci", "lr", STANDARD, protocol=p) for p in protos)]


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
        folds = fold_test_indices(ctx.run("uci", "lr", STANDARD, protocol=proto))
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
