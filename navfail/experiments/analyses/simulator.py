"""Beyond the paper: the closed-loop frontier, how the conclusions depend on the
simulator's settings, and folds grouped by map.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from navfail import paper
from navfail.experiments.analyses.common import (
    STANDARD,
    lift_note,
)
from navfail.experiments.analyses.context import Context
from navfail.experiments.analyses.tables import (
    cell,
    composition,
    opt_float,
    row,
    summary_cells,
    table,
)
from navfail.files import copy_file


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
                                     ctx.run(key, tree, STANDARD).summary(t).items()}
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
            if model == "lr" and w == STANDARD:
                cells["auroc"]["paper"] = opt_float(paper.TABLE1[("lr", "standard")]["auroc"])
            if model == tree:
                cells["auroc"]["paper"] = opt_float((paper.TABLE1.get((tree, "standard")) or {})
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
