"""Beyond the paper: the closed-loop frontier, how the conclusions depend on the
simulator's settings, and folds grouped by map.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from navfail.files import copy_file
from navfail.training.spec import RunSpec
from study import paper
from study.analyses.common import (
    STANDARD,
    lift_note,
)
from study.analyses.context import Context
from study.analyses.tables import (
    cell,
    composition,
    opt_float,
    row,
    summary_cells,
    table,
)


def closed_loop_config(cfg: dict[str, Any]) -> DictConfig:
    """The ``python -m study.closed_loop`` config the reproduction's closed loop runs: the
    settings of ``study/configs/closed_loop.yaml`` with ``analyses.closed_loop`` on top,
    and the reproduction's models."""
    base = OmegaConf.to_container(OmegaConf.load(
        Path(cfg["paths"]["root_dir"]) / "study" / "configs" / "closed_loop.yaml"),
        resolve=False)
    for k in ("defaults", "task_name", "hydra"):
        base.pop(k, None)
    cl = dict(cfg["analyses"]["closed_loop"])
    return OmegaConf.create({**base, "data": cfg["data"]["sim_collision"],
                             "models": cfg["models"], "paths": cfg["paths"], **cl})


CL_METRICS = ["episodes_in_contact", "contacts_ci_lo", "contacts_ci_hi", "success_rate",
              "success_ci_lo", "success_ci_hi", "goal_rate", "extra_time_p50_s",
              "extra_time_p90_s", "slowed_fraction", "offline_fpr"]


def _cl_row(r: dict) -> dict:
    return row({"maps": r["maps"], "limit": r["max_steps"], "condition": r["name"],
                "kind": r["kind"], "policy": r["policy"]}, {
        "episodes_in_contact": cell(r["episodes_in_contact"]),
        "contacts_ci_lo": cell(r["episodes_in_contact_ci95"][0]),
        "contacts_ci_hi": cell(r["episodes_in_contact_ci95"][1]),
        "success_rate": cell(r["success_rate"]),
        "success_ci_lo": cell(r["success_rate_ci95"][0]),
        "success_ci_hi": cell(r["success_rate_ci95"][1]),
        "goal_rate": cell(r["goal_rate"]),
        "extra_time_p50_s": cell(r["extra_time_p50_s"]),
        "extra_time_p90_s": cell(r["extra_time_p90_s"]),
        "slowed_fraction": cell(r["slowed_fraction"]),
        "offline_fpr": cell(r["offline_fpr"])})


def closed_loop(ctx: Context) -> dict[str, Any]:
    """Beyond the paper: learned monitors against the hand rules in the loop, on seen and
    held-out maps; the report shows the baselines, the Pareto sets and the verdict."""

    from study.closed_loop.experiment import run_closed_loop

    cfg = closed_loop_config(ctx.cfg)
    out = ctx.fig_dir / "closed_loop"
    out.mkdir(parents=True, exist_ok=True)
    stored = run_closed_loop(cfg, out)  # as computed (closed_loop.json writes NaN as null)
    records = stored["records"]
    copy_file(out / "closed_loop.png", ctx.fig_dir / "closed_loop.png")
    verdict = stored["verdict"]
    round_rows = [row({"round": r["round"]}, {
        "training_windows": cell(r["training_windows"]),
        "on_policy_windows": cell(r["on_policy_windows"]),
        "threshold": cell(r["threshold"]), "slowed_fraction": cell(r["slowed_fraction"]),
        "offline_fpr": cell(r["offline_fpr"]),
        "alert_over_offline_fpr": cell(r["alert_over_offline_fpr"]),
        "in_loop_positive_share": cell(r["in_loop_positive_share"]),
        "no_monitor_positive_share": cell(r.get("no_monitor_positive_share")),
        "in_loop_fpr": cell(r["in_loop_fpr"]),
        "in_loop_fpr_over_offline_fpr": cell(r["in_loop_fpr_over_offline_fpr"]),
        "episodes_in_contact": cell(r["episodes_in_contact"]),
        "success_rate": cell(r["success_rate"]),
        "extra_time_p50_s": cell(r["extra_time_p50_s"]),
        "extra_time_p90_s": cell(r["extra_time_p90_s"])}) for r in stored.get("adapt") or []]
    shown = [r for r in records if r["pareto"] or r["kind"] in ("none", "always", "oracle")]
    vrows = []
    for g in verdict["groups"]:
        for f in g["floors"]:
            for q, who in (("q1", "learned vs rules"), ("q2", "cost-sensitive vs "
                                                            "class-balanced")):
                c = f[q]
                if c is None:
                    continue
                vrows.append(row({"maps": g["maps"], "limit": g["max_steps"],
                                  "success_floor": f"{f['floor']:g}", "question": who,
                                  "first": f"{c['first']} ({c['first_policy']})",
                                  "second": f"{c['second']} ({c['second_policy']})",
                                  "winner": c["winner"]},
                                 {"first_contacts": cell(c["first_contacts"]),
                                  "second_contacts": cell(c["second_contacts"]),
                                  "difference": cell(c["diff"]), "ci_lo": cell(c["lo"]),
                                  "ci_hi": cell(c["hi"]),
                                  "first_success": cell(c["first_success"]),
                                  "second_success": cell(c["second_success"])}))
    s = cfg
    monitors = ", ".join(s.monitors)
    return {"tables": {
        "closed_loop": table(
            f"Beyond the paper: the closed loop, baselines and Pareto sets ({s.eval_episodes} "
            f"unseen episodes of the collision-inclusive simulator per map set, "
            f"{len(records)} conditions)", ["maps", "limit", "condition", "kind", "policy"],
            CL_METRICS, [_cl_row(r) for r in shown],
            "Success: the goal without contact. Extra time: mission time minus no monitor's "
            "on the same episode (a failed episode counts at the time limit), p50 and p90 "
            "over episodes. 95 % bootstrap intervals over episodes. Learned monitors "
            f"({monitors}; weightings {', '.join(s.weightings)}; training seeds "
            f"{', '.join(str(x) for x in s.train_seeds)}): trained on fold 0 of each seed's "
            "data, thresholds chosen on its calibration episodes (false-alarm budgets) or "
            "fixed, then frozen; each row is the recipe averaged over the seeds, episode by "
            "episode, so contacts may be fractional. Rules: the clearance and time-to-"
            "collision rules at their own limits and at calibrated budgets, run through the "
            "same monitor path. Held-out maps: drawn from layout seed "
            f"{s.heldout_layout_seed}, which no monitor trained on. The oracle is "
            "privileged and no upper bound on the frontier; it is left out of the Pareto "
            "sets. offline_fpr: the monitor's FPR on its fold's test windows at the same "
            "threshold, beside the time it responds in the loop."),
        "closed_loop_verdict": table(
            "Beyond the paper: the closed-loop verdict, floor by floor (chosen on the even "
            "episodes, judged on the odd ones)", ["maps", "limit", "success_floor",
                                                 "question", "first", "second", "winner"],
            ["first_contacts", "second_contacts", "difference", "ci_lo", "ci_hi",
             "first_success", "second_success"], vrows, verdict["text"]),
        **({"closed_loop_responds_to": table(
            "Beyond the paper: what each side of the verdict's chosen pair responds to "
            "(the states with its response on)", ["side", "condition", "policy", "maps"],
            ["responding_ticks", "no_near_miss_ahead", "no_collision_ahead",
             "clearance_opening", "median_clearance_m"], [
                row({k: r[k] for k in ("side", "condition", "policy", "maps")},
                    {k: cell(r[k]) for k in ("responding_ticks", "no_near_miss_ahead",
                                              "no_collision_ahead", "clearance_opening",
                                              "median_clearance_m")})
                for r in stored["responds_to"]],
            "The pair the verdict compared at its highest floor on the headline maps (a "
            "learned recipe's first training seed), on the same evaluation episodes. "
            "no_near_miss_ahead, no_collision_ahead: the share of the responding ticks in "
            "which the nominal controller, driving on from that state, would meet no "
            "near-miss or worse (no collision) within the horizon: responses the state did "
            "not need. clearance_opening: the share in which the true clearance is larger "
            "than a tick before. median_clearance_m: the true clearance while responding.")}
           if stored.get("responds_to") else {}),
        **({"closed_loop_rounds": table(
            "Beyond the paper: on-policy retraining, round by round (each round's monitor on "
            "the evaluation episodes)", ["round"],
            ["training_windows", "on_policy_windows", "threshold", "slowed_fraction",
             "offline_fpr", "alert_over_offline_fpr", "in_loop_positive_share",
             "no_monitor_positive_share", "in_loop_fpr", "in_loop_fpr_over_offline_fpr",
             "episodes_in_contact", "success_rate", "extra_time_p50_s",
             "extra_time_p90_s"], round_rows,
            (verdict.get("q3") or {}).get("text", "") + " in_loop_positive_share: the "
            "share of the monitor's running ticks in which the nominal controller, driving "
            "on from that state, would meet a failure within the horizon (the training "
            "target), and no_monitor_positive_share the same share without a monitor on "
            "the same episodes; in_loop_fpr: the share of the other ticks in which the "
            "response was on, the in-loop counterpart of the offline FPR.")}
            if round_rows else {})},
        "figures": ["closed_loop.png"],
        "facts": {"verdict": {k: v for k, v in verdict.items() if k != "groups"},
                  "groups": verdict["groups"], "n_conditions": len(records)}}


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


def _variants(ctx: Context) -> dict[str, dict[int, str]]:
    """Each simulator variant's data key per layout seed, registered on ``ctx``."""
    a = ctx.analysis["scenarios"]
    out = {"default": {ls: _variant(ctx, f"layout_seed={ls}", {"layout_seed": ls})
                       for ls in a["layout_seeds"]}}
    for name, over in (a.get("variants") or {}).items():
        out[name] = {0: _variant(ctx, name, over)}
    return out


def scenarios_runs(ctx: Context) -> list[RunSpec]:
    """What :func:`scenarios` reads: on each variant, the LR under each weighting and the
    class-balanced tree model."""
    a = ctx.analysis["scenarios"]
    return [spec for keys in _variants(ctx).values() for key in keys.values()
            for spec in (*(ctx.spec(key, "lr", w) for w in a["weightings"]),
                         ctx.spec(key, str(a["tree_model"]), STANDARD))]


def scenarios(ctx: Context) -> dict[str, Any]:
    """How the headline results depend on the simulator: the default over several layout
    seeds (mean +/- std over seeds), then per-episode maps and beam-only sensing."""
    a = ctx.analysis["scenarios"]
    ws, tree = list(a["weightings"]), str(a["tree_model"])
    mets = ["auroc", "hsr", "fpr", "hsr_lift", "missed_cost"]
    variants = {name: {ls: _headline(ctx, key, ws, tree) for ls, key in keys.items()}
                for name, keys in _variants(ctx).items()}
    rows, facts = [], {}
    for vname, by_seed in variants.items():
        facts[vname] = {}
        for cond in [*(f"lr/{w}" for w in ws), f"{tree}/class_balanced"]:
            vals = {m: [by_seed[s][cond][m] for s in by_seed] for m in
                    ("auroc", "hsr", "fpr", "missed_cost")}
            vals["hsr_lift"] = [h - f for h, f in zip(vals["hsr"], vals["fpr"], strict=True)]
            many = len(by_seed) > 1
            cells = {m: cell(float(np.mean(v)), None,
                             float(np.std(v, ddof=1)) if many else None)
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
    implied = paper.implied_failure_windows()
    return {"tables": {
        "headline": table("How the headline results depend on the simulator (LR ablation "
                          "conditions and the class-balanced tree model, threshold 0.5)",
                          ["simulator", "layout_seeds", "model", "weighting"], mets, rows,
                          "default: shared maps and the clearance channel (sensing "
                          "'paper'), mean +/- sample std (ddof = 1) over the layout "
                          "seeds; the other rows change one or two settings of the default "
                          "at layout seed 0 (configs/reproduce.yaml, "
                          "analyses.scenarios.variants). The paper's values are its Table 4 "
                          "(LR) and Table 1 (AUROC). "
                          + lift_note()),
        "composition": table("Sample composition (windows after majority subsampling, "
                             "by worst severity ahead; mean over layout seeds)",
                             ["simulator", "layout_seeds"],
                             ["normal", "path_deviation", "near_miss", "collision"],
                             comp_rows, "The paper: 30,000 normal and 23,088 failure windows "
                             "(section 4.3), about "
                             f"{implied['path_deviation']:,} path deviation and "
                             f"{implied['near_miss']:,} near-miss "
                             "(its 294,000 candidate windows times the shares of section "
                             "3.5).")},
        "facts": facts}


def unseen_maps_runs(ctx: Context) -> list[RunSpec]:
    """What :func:`unseen_maps` reads: each model and weighting under both fold schemes."""
    a = ctx.analysis["unseen_maps"]
    return [ctx.spec("sim", m, w, protocol=p) for m in a["models"] for w in a["weightings"]
            for p in ("group_kfold", "layout_kfold")]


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
