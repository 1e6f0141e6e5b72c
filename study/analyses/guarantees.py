"""Beyond the paper: conformal risk control of the missed consequence cost, checked.

For each model and weighting, the cross-validated test predictions (every
episode scored by a model that never saw it) are split at random, by episode,
into a calibration half and a test half, ``n_splits`` times. On each split the
threshold of :func:`navfail.calibration.crc_threshold` is set on the calibration
half for each ``alpha`` and measured on the test half: the realised risk (mean
test-episode loss), the false-positive rate and the high-severity recall. The
splits are the same for every model and weighting (same episodes, same seed), so
their false alarms at equal guaranteed risk compare pairwise.

What this checks: a random split of a fixed set of scored episodes makes the
calibration and test episodes exchangeable by construction, so the mean realised
risk over splits must stay at or below ``alpha`` (up to Monte-Carlo error). The
episodes of one pool are scored by the fold models of the cross-validation; a
deployed monitor calibrates its own model on its own calibration episodes
(``scripts/train.py calibration=crc``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from navfail.calibration import crc_split_check
from navfail.training.spec import RunSpec
from study.analyses.context import Context
from study.analyses.tables import cell, row, table

#: Columns of ``tables/guarantees__crc.csv``.
#: Learn-then-Test's columns beside CRC's.
LTT_COLUMNS = ["ltt_realized_risk_mean", "ltt_exceed_share", "ltt_fpr_mean"]
TIDY_COLUMNS = ["model", "weighting", "alpha", "realized_risk_mean", "realized_risk_p90",
                "fpr_mean", "threshold_mean", "n_calibration_episodes", "loss", "hsr_mean",
                "risk_no_alert", "splits", "crc_exceed_share", *LTT_COLUMNS]
METRICS = ["realized_risk_mean", "realized_risk_p90", "fpr_mean", "hsr_mean",
           "threshold_mean", "risk_no_alert", "n_calibration_episodes", "crc_exceed_share",
           *LTT_COLUMNS]


def guarantees_runs(ctx: Context) -> list[RunSpec]:
    """What :func:`guarantees` reads: each configured run and each rule."""
    return crc_specs(ctx, "sim", [*ctx.analysis["guarantees"]["runs"], *rule_runs(ctx)])


def crc_specs(ctx: Context, data: str, runs: list[dict]) -> list[RunSpec]:
    """The cross-validations :func:`crc_records` reads for ``runs`` on ``data``."""
    return [ctx.spec(data, entry["model"], w) for entry in runs for w in entry["weightings"]]


def guarantees(ctx: Context) -> dict[str, Any]:
    """Realised risk, false alarms and thresholds of CRC over random episode splits."""
    cfg = ctx.analysis["guarantees"]
    return guarantee_result(ctx, "sim", [*cfg["runs"], *rule_runs(ctx)], cfg,
                            figure="guarantees.png")


def rule_runs(ctx: Context) -> list[dict]:
    """The hand rules as CRC runs (one weighting: a rule trains on nothing)."""
    from study.analyses.common import RULE_SCHEME, rule_names

    return [{"model": n, "weightings": [RULE_SCHEME]} for n in rule_names(ctx)]


def crc_records(ctx: Context, data: str, runs: list[dict], cfg: dict[str, Any]
                ) -> tuple[list[dict], dict]:
    """One record per (model, weighting, loss, alpha) on data ``data``, and each cell's
    per-split FPRs."""
    t = ctx.table(data)
    alphas = [float(a) for a in cfg["alphas"]]
    records, fpr_splits = [], {}
    pooled = {(entry["model"], w): ctx.run(data, entry["model"], w).pooled()
              for entry in runs for w in entry["weightings"]}
    delta = None if cfg.get("ltt_delta") is None else float(cfg["ltt_delta"])
    for entry in runs:
        model = entry["model"]
        for w in entry["weightings"]:
            p, idx = pooled[(model, w)]
            for loss in cfg["losses"]:
                r = crc_split_check(p, t.cost[idx], t.target[idx], t.group[idx], alphas,
                                    n_splits=int(cfg["n_splits"]),
                                    cal_share=float(cfg["cal_share"]), seed=ctx.seed,
                                    loss=loss, levels=t.levels, delta=delta)
                fpr_splits[(model, w, loss)] = r["fpr"]
                for j, a in enumerate(alphas):
                    ok = not np.isnan(r["threshold"][0, j])
                    risk = r["realized_risk"][:, j]
                    records.append({
                        "model": model, "weighting": w, "alpha": a, "loss": loss,
                        "realized_risk_mean": float(risk.mean()) if ok else None,
                        "realized_risk_p90": float(np.percentile(risk, 90)) if ok else None,
                        "fpr_mean": float(r["fpr"][:, j].mean()) if ok else None,
                        "hsr_mean": float(r["hsr"][:, j].mean()) if ok else None,
                        "threshold_mean": float(r["threshold"][:, j].mean()) if ok else None,
                        "n_calibration_episodes": int(r["n_calibration_episodes"]),
                        "risk_no_alert": r["risk_no_alert"], "splits": int(cfg["n_splits"]),
                        "crc_exceed_share": float((risk > a).mean()) if ok else None,
                        **_ltt_cells(r, j, a)})
    return records, fpr_splits


def _ltt_cells(r: dict, j: int, alpha: float) -> dict[str, float | None]:
    """Learn-then-Test's cells of one alpha: mean realised risk and FPR over the splits,
    and the share of splits whose realised risk exceeds alpha (None without LTT)."""
    if "ltt_realized_risk" not in r:
        return dict.fromkeys(LTT_COLUMNS)
    risk = r["ltt_realized_risk"][:, j]
    return {"ltt_realized_risk_mean": float(risk.mean()),
            "ltt_exceed_share": float((risk > alpha).mean()),
            "ltt_fpr_mean": float(r["ltt_fpr"][:, j].mean())}


def guarantee_result(ctx: Context, data: str, runs: list[dict], cfg: dict[str, Any],
                     figure: str | None = None, title: str = "") -> dict[str, Any]:
    """Tables, facts (does the guarantee hold; which weighting pays fewest false alarms)
    and, optionally, the FPR-against-alpha figure for ``runs`` on data ``data``."""
    t = ctx.table(data)
    alphas = [float(a) for a in cfg["alphas"]]
    records, fpr_splits = crc_records(ctx, data, runs, cfg)
    facts: dict[str, Any] = {"alphas": alphas}
    feasible = [r for r in records if r["realized_risk_mean"] is not None]
    excess = [r["realized_risk_mean"] - r["alpha"] for r in feasible]
    facts["guarantee"] = {
        "cells": len(feasible), "infeasible": len(records) - len(feasible),
        "worst_excess": float(max(excess)) if feasible else None,
        "worst": max(feasible, key=lambda r: r["realized_risk_mean"] - r["alpha"])
        if feasible else None,
        "n_calibration_episodes": records[0]["n_calibration_episodes"] if records else 0}
    ltt = [r for r in records if r["ltt_exceed_share"] is not None]
    if ltt:
        worst = max(ltt, key=lambda r: r["ltt_exceed_share"])
        crc = [r["crc_exceed_share"] for r in feasible]
        facts["ltt"] = {"delta": float(cfg["ltt_delta"]), "cells": len(ltt),
                        "worst_exceed_share": worst["ltt_exceed_share"], "worst": worst,
                        "crc_exceed_share_max": max(crc) if crc else None,
                        "crc_exceed_share_mean": float(np.mean(crc)) if crc else None}
    facts["cost_sensitive_against_class_balanced"] = _cs_against_cb(
        runs, cfg["losses"], alphas, fpr_splits)
    tables = {}
    for loss in cfg["losses"]:
        rows = [row({"model": r["model"], "weighting": r["weighting"], "alpha": f"{r['alpha']:g}"},
                    {m: cell(r[m]) for m in METRICS})
                for r in records if r["loss"] == loss]
        tables[f"crc_{loss}"] = table(
            f"{title}Conformal risk control, loss {loss}: realised risk, false alarms and "
            f"thresholds over {cfg['n_splits']} random calibration/test splits of the "
            "test episodes", ["model", "weighting", "alpha"], METRICS, rows,
            _note(loss, records, t.levels.collision), data=t)
    figures = []
    if ctx.fig_dir is not None and figure:
        from study.report.figures import fpr_against_alpha

        ctx.fig_dir.mkdir(parents=True, exist_ok=True)
        figures.append(fpr_against_alpha([r for r in records if r["loss"] == "missed_cost"],
                                         ctx.fig_dir / figure))
    return {"tables": tables, "figures": figures, "facts": facts,
            "tidy": {"crc": {"columns": TIDY_COLUMNS, "records": records}}}


def _note(loss: str, records: list[dict], largest: float) -> str:
    n = records[0]["n_calibration_episodes"] if records else 0
    what = ("missed cost of every failure window" if loss == "missed_cost"
            else "missed cost of near-miss and collision windows only")
    return (f"Loss of an episode: the {what}, averaged over the episode's windows and "
            f"divided by the largest cost ({largest:g}), so in [0, 1]. Threshold: the largest with "
            "(n/(n+1)) R_n + 1/(n+1) <= alpha on the n = "
            f"{n} calibration episodes of a split; realised risk: the mean loss of the "
            "other half's episodes at that threshold (mean and 90th percentile over "
            "splits); fpr and hsr on the test half's windows; risk_no_alert: the risk of a "
            "monitor that never alerts (an alpha at or above it is met by silence, threshold "
            "1). Cells without values: alpha "
            f"below the floor 1/(n+1) = {1 / (n + 1):.4f} of this calibration size. "
            "crc_exceed_share: the share of splits whose realised risk exceeds alpha (CRC "
            "bounds the mean, so some do). ltt_*: Learn-then-Test (navfail.calibration."
            "ltt_threshold, ltt_delta of the analysis settings) on the same splits: its "
            "threshold certifies risk <= alpha with probability 1 - delta, so "
            "ltt_exceed_share should stay near or below delta; it has no floor (it alerts "
            "on every window where it cannot certify).")


def _cs_against_cb(runs: list[dict], losses: list[str], alphas: list[float], fpr: dict
                   ) -> dict[str, Any]:
    """Per model and alpha (loss missed_cost): the cost-sensitive weighting with the lowest
    mean FPR against class-balanced training, split by split: the share of splits on
    which each side pays fewer false alarms (the verdict's rule reads the shares)."""
    out: dict[str, Any] = {}
    for entry in runs:
        model, weightings = entry["model"], list(entry["weightings"])
        cs = [w for w in weightings if w != "class_balanced"]
        if "class_balanced" not in weightings or not cs or "missed_cost" not in losses:
            continue
        out[model] = {}
        for j, a in enumerate(alphas):
            cb = fpr[(model, "class_balanced", "missed_cost")][:, j]
            f = np.stack([fpr[(model, w, "missed_cost")][:, j] for w in cs])
            if np.isnan(f).all() or np.isnan(cb).all():
                continue
            k = int(np.argmin(f.mean(axis=1)))
            cs_share, cb_share = float((f[k] < cb).mean()), float((cb < f[k]).mean())
            out[model][f"{a:g}"] = {
                "cost_sensitive": cs[k], "fpr_cost_sensitive": float(f[k].mean()),
                "fpr_class_balanced": float(cb.mean()), "cost_sensitive_share": cs_share,
                "class_balanced_share": cb_share}
    return out
