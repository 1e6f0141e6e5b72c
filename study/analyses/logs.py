"""Beyond the paper: every model and weighting, and the guarantee, on your own episode
logs (``data.logs.path``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from navfail.training.spec import RunSpec
from study.analyses.common import (
    CONDITION_NAMES,
    fold_test_indices,
    lift_note,
    rule_label,
    rule_rows,
    rule_specs,
    trivial_rows,
)
from study.analyses.context import Context
from study.analyses.guarantees import crc_specs, guarantee_result, rule_runs
from study.analyses.tables import (
    row,
    summary_cells,
    table,
)


def _crc_runs(ctx: Context) -> list[dict]:
    cfg = ctx.analysis["logs"]
    return [{"model": m, "weightings": list(cfg["weightings"])}
            for m in cfg["models"]] + rule_runs(ctx)


def logs_runs(ctx: Context) -> list[RunSpec]:
    """What :func:`logs` reads: every model under every weighting, and every rule."""
    return [*crc_specs(ctx, "logs", _crc_runs(ctx)), *rule_specs(ctx, "logs")]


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
    rrows, rfacts = rule_rows(ctx, "logs", metrics,
                              lambda n: {"model": rule_label(ctx, n), "weighting": "-"})
    rows += rrows
    facts |= rfacts
    rows += trivial_rows(t, fold_test_indices(run), metrics,
                         lambda n: {"model": CONDITION_NAMES[n], "weighting": "-"})
    files = ", ".join(Path(f).name for f in t.info.get("files", []))
    res = guarantee_result(ctx, "logs", _crc_runs(ctx), cfg["guarantees"],
                           title="Your logs: ")
    res["tables"] = {"models": table(
        f"Your logs ({files}; {t.info.get('episodes', '?')} episodes): every model and "
        "weighting (episode-level GroupKFold)", ["model", "weighting"], metrics, rows,
        "Missed cost is per test fold. " + lift_note(), data=t), **res["tables"]}
    res["facts"] = {"runs": facts, **res["facts"]}
    return res
