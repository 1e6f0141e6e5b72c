"""``REPRODUCTION.md`` and tidy CSV/JSON tables from the analyses' results.

Every cell prints ours (with its spread over folds), the paper's value and the
difference ``ours - paper``. The verdicts are computed from the results by
:func:`verdicts`, never typed by hand.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from itertools import pairwise
from pathlib import Path
from typing import Any

from navfail.files import write_csv, write_json

SECTIONS = (
    ("models", "1. Standard and cost-sensitive performance (Tables 1 and 2, sections 5.1-5.2)"),
    ("latency", "2. Inference latency (section 5.4)"),
    ("sensitivity", "3. Sensitivity to lambda and to the cost ratio (section 5.5)"),
    ("uci", "4. UCI SCITOS G5 wall-following robot (Table 3, section 5.6)"),
    ("ablation", "5. Five-condition ablation (Table 4, section 5.7)"),
    ("matched_fpr", "6. Matched-FPR comparison and the frontier (Table 5, sections 4.4, 5.7)"),
    ("paired", "7. Paired fold-level differences and their uncertainty (Table 6, section 5.8)"),
    ("robustness", "8. Coefficient robustness (Table 7, section 5.9)"),
    ("strata", "9. Risk-stratified terciles (Table 8, section 5.10)"),
    ("collision", "10. Collision-inclusive evaluation (Table 9, section 5.11)"),
    ("importance", "11. Feature importance (section 6.4)"),
    ("figures", "12. Figures (Figure 1, Figure 2, the safety frontier, the lambda curve)"),
    ("closed_loop", "13. Closed-loop frontier: monitors, rules and an oracle (beyond the paper)"),
    ("scenarios", "14. How the conclusions depend on the simulator (beyond the paper)"),
    ("unseen_maps", "15. Unseen maps: folds grouped by layout (beyond the paper)"),
    ("guarantees", "16. Guaranteed safety: conformal control of the missed cost "
                   "(beyond the paper)"),
    ("logs", "17. Your own episode logs: models, weightings and the guarantee "
             "(data.logs.path; beyond the paper)"),
)

COUNTS = ("missed_cost", "missed_collision_cost", "d_missed", "collisions",
          "near_miss_steps", "rank", "folds_same_sign_as_paper", "normal", "path_deviation",
          "near_miss", "collision", "episodes_in_contact", "contacts_ci_lo", "contacts_ci_hi",
          "n_calibration_episodes")


def fmt(metric: str, x: float | None) -> str:
    """A number as the report prints it (ASCII minus, so every cell parses)."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    if metric in COUNTS or abs(x) >= 100:
        return f"{x:,.0f}"
    if metric.endswith("_p"):
        return f"{x:.2g}" if x >= 1e-4 else f"{x:.1e}"
    if metric.startswith("ms_"):
        return f"{x:.5f}"
    if metric.endswith("_s") or metric.endswith("_s_per_fold"):
        return f"{x:.2f}"
    return f"{x:.3f}"


def fmt_cell(metric: str, c: dict[str, float | None]) -> str:
    s = fmt(metric, c["ours"])
    if c.get("std") is not None and not math.isnan(c["std"]) and c["ours"] is not None:
        s += f" ± {fmt(metric, c['std'])}"
    if c.get("paper") is not None:
        d = None if c["ours"] is None or math.isnan(c["ours"]) else c["ours"] - c["paper"]
        sign = "+" if d is not None and d >= 0 else ""
        s += f" (paper {fmt(metric, c['paper'])}, Δ {sign}{fmt(metric, d)})"
    return s


def markdown_table(t: dict[str, Any]) -> str:
    head = "| " + " | ".join(t["labels"] + t["metrics"]) + " |"
    lines = [f"**{t['title']}**", "", head,
             "|" + "---|" * (len(t["labels"]) + len(t["metrics"]))]
    for r in t["rows"]:
        vals = [r["labels"][k] for k in t["labels"]]
        vals += [fmt_cell(m, r["cells"][m]) if m in r["cells"] else "" for m in t["metrics"]]
        lines.append("| " + " | ".join(vals) + " |")
    if t.get("note"):
        lines += ["", t["note"]]
    return "\n".join(lines)


def tidy_rows(analysis: str, name: str, t: dict[str, Any]) -> list[dict[str, Any]]:
    """One record per (row, metric): ours, std, paper, difference."""
    out = []
    for r in t["rows"]:
        for m in t["metrics"]:
            c = r["cells"].get(m)
            if c is None:
                continue
            diff = (c["ours"] - c["paper"] if c["paper"] is not None and c["ours"] is not None
                    else None)
            out.append({"analysis": analysis, "table": name,
                        "row": "; ".join(f"{k}={v}" for k, v in r["labels"].items()),
                        "metric": m, "ours": c["ours"], "std": c["std"],
                        "paper": c["paper"], "diff": diff})
    return out


def write_tables(results: dict[str, dict], out_dir: Path) -> list[Path]:
    """``tables/<analysis>__<table>.csv`` and ``.json`` for every table."""
    paths = []
    for analysis, res in results.items():
        for name, t in res.get("tables", {}).items():
            recs = tidy_rows(analysis, name, t)
            base = out_dir / "tables" / f"{analysis}__{name}"
            write_csv(base.with_suffix(".csv"), recs, ["analysis", "table", "row", "metric",
                                                       "ours", "std", "paper", "diff"])
            paths += [base.with_suffix(".csv"), write_json(base.with_suffix(".json"), recs)]
        # an analysis's own wide tables (one record per condition, named columns)
        for name, tidy in res.get("tidy", {}).items():
            base = out_dir / "tables" / f"{analysis}__{name}"
            write_csv(base.with_suffix(".csv"), tidy["records"], tidy["columns"])
            paths += [base.with_suffix(".csv"),
                      write_json(base.with_suffix(".json"), tidy["records"])]
    return paths


# ---------------------------------------------------------------- verdicts


def _g(results: dict, analysis: str) -> dict | None:
    r = results.get(analysis)
    return None if r is None else r.get("facts")


def _v(status: str, claim: str, evidence: str) -> dict[str, str]:
    return {"status": status, "claim": claim, "evidence": evidence}


#: How a claimed gain is judged, printed above the verdicts.
GAIN_RULE = ("A claimed recall gain *holds* only if its paired 95 % interval (bootstrap over "
             "test episodes, section 7) excludes zero, where the report has one, and it "
             "beats the class-balanced LR's "
             "safety frontier (its HSR with a threshold chosen on calibration episodes for the "
             "same or a higher FPR, section 6); a gain the class-balanced model reaches by "
             "moving its threshold is called an *operating-point effect*. A step between two "
             "methods smaller than their spread over folds is *inside fold noise*.")


def _frontier(R: dict, hsr: float, fpr: float) -> tuple[bool | None, str]:
    """Does (hsr, fpr) beat the class-balanced LR's frontier at the same or a higher FPR?"""
    fr = (_g(R, "matched_fpr") or {}).get("frontier", {})
    pts = sorted((v["fpr"], v["hsr"]) for k, v in fr.items()
                 if k.startswith("lr/class_balanced/"))
    if not pts:
        return None, ""  # no frontier in these results: the rule cannot be applied
    at = [(f, h) for f, h in pts if f >= fpr - 0.01]
    if not at:
        top = max((f for f, _ in pts), default=float("nan"))
        return None, (f"its FPR {fpr:.3f} lies beyond the measured class-balanced frontier "
                      f"(FPR <= {top:.3f})")
    f, h = at[0]
    return hsr > h, f"class-balanced frontier at FPR {f:.3f}: HSR {h:.3f}"


def _apply_rule(status: str, ev: str, R: dict, hsr: float, fpr: float) -> tuple[str, str]:
    if status == "does not hold":
        return status, ev
    beats, note = _frontier(R, hsr, fpr)
    if not note:
        return status, ev
    if beats is False:
        return "operating-point effect", f"{ev}; {note}"
    if beats is None:
        return ("holds partly" if status == "holds" else status), f"{ev}; {note}"
    return status, f"{ev}; {note}"


def _claim_fixed(R: dict) -> dict | None:
    f = _g(R, "ablation")
    if f is None:
        return None
    cb, fx = f["class_balanced"], f["fixed"]
    up = fx["hsr"] > cb["hsr"] and fx["missed_cost"] < cb["missed_cost"]
    close = abs(fx["fpr"] - 0.333) <= 0.1
    ev = (f"LR HSR {cb['hsr']:.3f} -> {fx['hsr']:.3f} (paper 0.851 -> 0.985), missed cost "
          f"{cb['missed_cost']:,.0f} -> {fx['missed_cost']:,.0f} (paper 1,940 -> 313), at FPR "
          f"{cb['fpr']:.3f} -> {fx['fpr']:.3f} (paper 0.143 -> 0.333); HSR - FPR "
          f"{cb['hsr'] - cb['fpr']:+.3f} -> {fx['hsr'] - fx['fpr']:+.3f}")
    status = "holds" if up and close else "holds partly" if up else "does not hold"
    if up and not close:
        ev += "; the direction holds but the gain is bought at a far higher false-alarm rate"
    status, ev = _apply_rule(status, ev, R, fx["hsr"], fx["fpr"])
    return _v(status, "Fixed weighting raises LR high-severity recall from 0.851 to 0.985 and "
              "cuts missed consequence cost from 1,940 to 313.", ev)


def _claim_adaptive(R: dict) -> dict | None:
    f = _g(R, "ablation")
    if f is None:
        return None
    fx, ad = f["fixed"], f["adaptive"]
    up = ad["hsr"] > fx["hsr"] and ad["missed_cost"] < fx["missed_cost"]
    ev = (f"adaptive HSR {ad['hsr']:.3f} (paper 0.998), missed cost {ad['missed_cost']:,.0f} "
          f"(paper 82), FPR {ad['fpr']:.3f} (paper 0.499); fixed HSR {fx['hsr']:.3f}, missed "
          f"{fx['missed_cost']:,.0f}; adaptive HSR - FPR {ad['hsr'] - ad['fpr']:+.3f}")
    near_trivial = ad["hsr"] - ad["fpr"] < 0.05
    if near_trivial:
        ev += " (close to the trivial rule that alerts on the same share at random)"
    status = ("does not hold" if not up else "holds partly" if near_trivial or
              abs(ad["hsr"] - 0.998) > 0.02 else "holds")
    dyn = f.get("dynamic")
    if dyn is not None and up and dyn["hsr"] >= ad["hsr"] and dyn["fpr"] <= ad["fpr"]:
        status = "holds partly"
        ev += (f"; dynamic-only weighting already reaches HSR {dyn['hsr']:.3f} at FPR "
               f"{dyn['fpr']:.3f}, so the adaptive term adds nothing")
    pb = (_g(R, "paired") or {}).get("bootstrap", {}).get("hsr")
    if pb is not None and up:
        ev += f"; paired ΔHSR vs fixed 95 % CI {pb['lo']:+.3f} to {pb['hi']:+.3f}"
        if pb["lo"] <= 0 <= pb["hi"]:
            status = "does not hold"
            ev += " (includes zero)"
    status, ev = _apply_rule(status, ev, R, ad["hsr"], ad["fpr"])
    return _v(status, "The adaptive extension reaches HSR 0.998 and missed cost 82.", ev)


def _claim_matched(R: dict) -> dict | None:
    f = _g(R, "matched_fpr")
    if f is None:
        return None
    ds, parts = [], []
    for key, fact in f.items():
        if not isinstance(fact, dict) or "d_hsr" not in fact:
            continue
        ds.append(fact["d_hsr"])
        own = " (the fixed LR's own, calibrated)" if key == "own" else ""
        parts.append(f"at target FPR {fact['target_fpr']:.3f}{own}: adaptive "
                     f"HSR {fact['adaptive']['hsr']:.3f} vs fixed {fact['fixed']['hsr']:.3f}, "
                     f"test FPR {fact['adaptive']['fpr']:.3f} vs {fact['fixed']['fpr']:.3f}")
    if not ds:
        return None
    ev = "; ".join(parts) + " (paper 0.986 vs 0.984 at 0.333)"
    if all(0 <= d <= 0.01 for d in ds):
        status = "holds"
    elif all(-0.01 <= d <= 0.01 for d in ds):
        status = "holds partly"
        ev += "; the gain is a conservative operating point, but at matched FPR adaptive is "
        ev += "no better (or slightly worse)"
    elif all(d < 0 for d in ds):
        status = "holds partly"
        ev += ("; the gain is all operating point: at matched FPR adaptive ranks worse than "
               "fixed")
    else:
        status = "does not hold"
    return _v(status, "Under matched false-positive rates the discriminative advantage of "
              "adaptive weighting is modest (0.986 vs 0.984): most of the gain is a more "
              "conservative operating point.", ev)


def _claim_folds(R: dict) -> dict | None:
    f = _g(R, "paired")
    if f is None:
        return None
    n = len(f["deltas"]["hsr"])
    both = sum(h > 0 and m < 0 for h, m in zip(f["deltas"]["hsr"], f["deltas"]["missed_cost"],
                                               strict=True))
    b = f["bootstrap"]
    ev = (f"adaptive beats fixed on HSR and missed cost in {both}/{n} folds; mean ΔHSR "
          f"{f['hsr']['mean']:+.3f} (95 % CI {b['hsr']['lo']:+.3f} to {b['hsr']['hi']:+.3f}; "
          f"paper +0.011 to +0.016), Δmissed {f['missed_cost']['mean']:+,.0f} per fold (CI "
          f"{b['missed_cost']['lo']:+,.0f} to {b['missed_cost']['hi']:+,.0f}; paper -175 to "
          f"-264), ΔFPR {f['fpr']['mean']:+.3f} (CI {b['fpr']['lo']:+.3f} to "
          f"{b['fpr']['hi']:+.3f}; paper +0.150 to +0.179); paired t p = "
          f"{f['hsr']['t_p']:.2g} for HSR")
    status = "holds" if both == n else "holds partly" if both >= n / 2 else "does not hold"
    return _v(status, "The effect is consistent across all five folds.", ev)


def _claim_coef(R: dict) -> dict | None:
    f = _g(R, "robustness")
    if f is None:
        return None
    s = f["scales"]
    hs = [x["hsr"] for x in s]
    fp = [x["fpr"] for x in s]
    mono = all(b >= a - 1e-3 for a, b in pairwise(fp))
    span = max(hs) - min(hs)
    ev = (f"HSR {min(hs):.3f}-{max(hs):.3f} over scales {s[0]['scale']:g}x-{s[-1]['scale']:g}x "
          f"(paper 0.995-0.999); FPR {fp[0]:.3f} -> {fp[-1]:.3f} "
          f"({'monotone' if mono else 'not monotone'}; paper 0.427 -> 0.548)")
    status = ("holds" if span <= 0.01 and mono else "holds partly" if span <= 0.03
              else "does not hold")
    return _v(status, "Results are stable across a threefold span of context coefficients.", ev)


def _claim_collision(R: dict) -> dict | None:
    f = _g(R, "collision")
    if f is None:
        return None
    cb, fx, ad = f["class_balanced"], f["fixed"], f["adaptive"]
    rec = [cb["collision_recall"], fx["collision_recall"], ad["collision_recall"]]
    mis = [cb["missed_collision_cost"], fx["missed_collision_cost"],
           ad["missed_collision_cost"]]
    mono = rec[0] <= rec[1] <= rec[2] and mis[0] >= mis[1] >= mis[2]
    ev = (f"collision recall {rec[0]:.3f} -> {rec[1]:.3f} -> {rec[2]:.3f} (paper 0.850 -> "
          f"0.966 -> 0.984), missed collision cost {mis[0]:,.0f} -> {mis[1]:,.0f} -> "
          f"{mis[2]:,.0f} per fold (paper 1,000 -> 225 -> 105), FPR {cb['fpr']:.3f} / "
          f"{fx['fpr']:.3f} / {ad['fpr']:.3f} (paper 0.235 / 0.413 / 0.799); "
          f"{f['n_collision_windows']:,} cost-25 windows (paper 1,341)")
    up = rec[2] > rec[0] and mis[2] < mis[0]
    status = "holds" if mono else "holds partly" if up else "does not hold"
    spread = f.get("collision_recall_std") or {}
    noise = max(spread.get("fixed") or 0.0, spread.get("adaptive") or 0.0)
    if status == "holds" and rec[2] - rec[1] < noise:
        status = "holds partly"
        ev += (f"; fixed -> adaptive ({rec[2] - rec[1]:+.3f}) is inside fold noise "
               f"(std over folds up to {noise:.3f})")

    return _v(status, "On the collision-inclusive data collision recall rises 0.850 -> 0.966 "
              "(fixed) -> 0.984 (adaptive) and missed collision cost falls 1,000 -> 105, at "
              "FPR 0.413 and 0.799.", ev)


def _claim_lambda(R: dict) -> dict | None:
    f = _g(R, "sensitivity")
    if f is None:
        return None
    lam = f["lambda"]
    hs, f1 = [x["hsr"] for x in lam], [x["f1"] for x in lam]
    up = all(b >= a - 2e-3 for a, b in pairwise(hs))
    down = all(b <= a + 2e-3 for a, b in pairwise(f1))
    ev = (f"lambda {lam[0]['lambda']:g} -> {lam[-1]['lambda']:g}: HSR {hs[0]:.3f} -> "
          f"{hs[-1]:.3f} (paper 0.823 -> 0.995), F1 {f1[0]:.3f} -> {f1[-1]:.3f} (paper 0.851 "
          f"-> 0.780), FPR {lam[0]['fpr']:.3f} -> {lam[-1]['fpr']:.3f}")
    status = "holds" if up and down else "holds partly" if hs[-1] > hs[0] else "does not hold"
    return _v(status, "As lambda rises from 0 to 4, HSR rises monotonically while F1 falls: "
              "lambda is a safety dial.", ev)


def _claim_ratio(R: dict) -> dict | None:
    f = _g(R, "sensitivity")
    if f is None:
        return None
    mild = next((x for x in f["cost_ratio"] if x["ratio"] == "1:2:5"), None)
    if mild is None:
        return None
    ev = (f"1:2:5 reaches HSR {mild['hsr']:.3f} (paper 0.960) at FPR {mild['fpr']:.3f}, "
          f"against class-balanced {f['baseline_hsr']:.3f} (paper 0.851)")
    gain = mild["hsr"] - f["baseline_hsr"]
    status = "holds" if gain >= 0.05 else "holds partly" if gain > 0 else "does not hold"
    status, ev = _apply_rule(status, ev, R, mild["hsr"], mild["fpr"])
    return _v(status, "Even the mildest cost ratio (1:2:5) lifts HSR well above the "
              "standard baseline.", ev)


def _claim_uci(R: dict) -> dict | None:
    f = _g(R, "uci")
    if f is None or "lr/cs/stratified" not in f:
        return None
    s, c = f["lr/std/stratified"], f["lr/cs/stratified"]
    b = f["lr/cs/blocked"]
    ev = (f"stratified folds: LR HSR {s['hsr']:.3f} -> {c['hsr']:.3f} (paper 0.679 -> 1.000), "
          f"F1 {s['f1']:.3f} -> {c['f1']:.3f} (paper 0.787 -> 0.815), FPR {s['fpr']:.3f} -> "
          f"{c['fpr']:.3f}; blocked folds: HSR {f['lr/std/blocked']['hsr']:.3f} -> "
          f"{b['hsr']:.3f}, F1 {f['lr/std/blocked']['f1']:.3f} -> {b['f1']:.3f}")
    perfect, better = c["hsr"] >= 0.99, c["f1"] > s["f1"]
    near_trivial = c["hsr"] - c["fpr"] < 0.05
    status = ("holds" if perfect and better and not near_trivial
              else "holds partly" if c["hsr"] > s["hsr"] else "does not hold")
    if near_trivial:
        ev += (f"; but at FPR {c['fpr']:.3f} cost-sensitive LR alerts on almost every window: "
               f"HSR - FPR {c['hsr'] - c['fpr']:+.3f}, close to the predict-all-positive rule")
    triv = f.get("all_positive/stratified")
    if triv is not None:
        ev += (f"; that trivial rule itself scores F1 {triv['f1']:.3f}, HSR {triv['hsr']:.3f}, "
               f"CW-F1 {triv['cw_f1']:.3f} on the stratified folds (paper's cost-sensitive LR: "
               "0.815, 1.000, 0.954)")
    return _v(status, "On the real SCITOS G5 data cost-sensitive LR reaches perfect HSR while "
              "improving F1.", ev)


def _claim_importance(R: dict) -> dict | None:
    f = _g(R, "importance")
    if not f:
        return None
    key = "rf/std" if "rf/std" in f else next(iter(f))
    r = f[key]["rank"]
    imp = f[key]["importance"]
    ev = (f"{key}: min_range_current rank {r['min_range_current']} "
          f"({imp['min_range_current']:.3f}; paper 0.412), sensor_noise rank "
          f"{r['sensor_noise']} ({imp['sensor_noise']:.3f}; paper 0.262); our top three: "
          f"{', '.join(f[key]['top'][:3])}")
    top2 = {r["min_range_current"], r["sensor_noise"]} == {1, 2}
    one = min(r["min_range_current"], r["sensor_noise"]) <= 3
    status = "holds" if top2 else "holds partly" if one else "does not hold"
    return _v(status, "The dominant features are current minimum range (0.412) and sensor "
              "noise level (0.262).", ev)


def _claim_architecture(R: dict) -> dict | None:
    f = _g(R, "models")
    if f is None:
        return None
    gains = {m.split("/")[0]: f[f"{m.split('/')[0]}/cs"]["hsr"] - f[f"{m.split('/')[0]}/std"]["hsr"]
             for m in f}
    if not {"lr", "xgb"} <= set(gains):
        return None
    order = sorted(gains, key=gains.get, reverse=True)
    ev = "HSR gain of cost-sensitive training: " + ", ".join(
        f"{m} {gains[m]:+.3f}" for m in order) + " (paper: lr +0.134 ... xgb +0.002)"
    status = ("holds" if order[0] == "lr" and order[-1] == "xgb" else "holds partly"
              if order[0] == "lr" or order[-1] == "xgb" else "does not hold")
    return _v(status, "Cost-sensitive training helps LR most and XGBoost least.", ev)


def _claim_strata(R: dict) -> dict | None:
    f = _g(R, "strata")
    if f is None:
        return None
    d = {k: v["d_hsr"] for k, v in f.items()}
    checks = [d["proximity/low"] > d["proximity/high"], d["sensing/low"] > d["sensing/high"],
              d["velocity/high"] > d["velocity/low"]]
    ev = ", ".join(f"{k} ΔHSR {v:+.3f}" for k, v in d.items()) + (
        " (paper proximity +0.205 / +0.002, velocity +0.003 / +0.065, sensing +0.122 / +0.001)")
    # the paper's gains in the bands it highlights: proximity low, sensing low, velocity high
    big = (d["proximity/low"] >= 0.1 and d["sensing/low"] >= 0.06
           and d["velocity/high"] >= 0.03)
    status = ("holds" if all(checks) and big else "holds partly" if any(checks)
              else "does not hold")
    if all(checks) and not big:
        ev += "; the pattern holds, but the gains are several times smaller than the paper's"
    return _v(status, "Adaptive gains are largest in the low-risk proximity and sensing bands "
              "and in the high-velocity band.", ev)


def _claim_floors(R: dict) -> dict | None:
    """Issue #10's floors on the default scenario (means over layout seeds)."""
    f = (_g(R, "scenarios") or {}).get("default")
    if not f or "lr/class_balanced" not in f:
        return None
    cb, fx = f["lr/class_balanced"], f.get("lr/fixed")
    tree = next((v for k, v in f.items() if k.endswith("/class_balanced")
                 and not k.startswith("lr/")), None)
    checks = [("LR class-balanced AUROC >= 0.92", cb["auroc"] >= 0.92, f"{cb['auroc']:.3f}"),
              ("LR class-balanced HSR >= 0.80 at FPR <= 0.18",
               cb["hsr"] >= 0.80 and cb["fpr"] <= 0.18,
               f"HSR {cb['hsr']:.3f} at FPR {cb['fpr']:.3f}")]
    if fx is not None:
        checks.append(("LR fixed HSR >= 0.97 at FPR <= 0.45",
                       fx["hsr"] >= 0.97 and fx["fpr"] <= 0.45,
                       f"HSR {fx['hsr']:.3f} at FPR {fx['fpr']:.3f}"))
    if tree is not None:
        checks.append(("tree model (class-balanced) AUROC >= 0.98", tree["auroc"] >= 0.98,
                       f"{tree['auroc']:.3f}"))
    met = sum(ok for _, ok, _ in checks)
    ev = "; ".join(f"{name}: {val} ({'met' if ok else 'not met'})" for name, ok, val in checks)
    ev += (". The maps and the controller were set by rules on label statistics only "
           "(docs/simulator.md); section 14 shows what each simulator setting changes.")
    status = ("holds" if met == len(checks) else "holds partly" if met else "does not hold")
    return _v(status, "(Beyond the paper) The default scenario reaches the simulator floors "
              "of issue #10 (means over layout seeds).", ev)


def _claim_closed_loop(R: dict) -> dict | None:
    f = _g(R, "closed_loop")
    if f is None or "verdict" not in f:
        return None
    v = f["verdict"]
    status = "holds" if v["floor_met"] else "does not hold"
    return _v(status, "(Beyond the paper) A learned monitor keeps the goal rate within 0.05 of "
              "no monitor while at least halving the episodes that end in contact.",
              v["text"])


def _claim_guarantee(R: dict) -> dict | None:
    f = _g(R, "guarantees")
    if f is None:
        return None
    g = f["guarantee"]
    claim = ("(Beyond the paper) Conformal risk control keeps the mean realised missed-cost "
             "risk at or below alpha, for every model and weighting; and at equal "
             "guaranteed risk, cost-sensitive training pays fewer false alarms than "
             "class-balanced training.")
    if not g["cells"]:
        return _v("not tested", claim, f"every alpha is below the floor of n = "
                  f"{g['n_calibration_episodes']} calibration episodes")
    w = g["worst"]
    silent = {}
    for r in R["guarantees"].get("tidy", {}).get("crc", {}).get("records", []):
        if r["loss"] == "missed_cost":  # the loss the comparison below reads
            silent[r["model"]] = r["risk_no_alert"]
    ev = (f"Guarantee rule: mean realised risk over the splits <= alpha + {f['tolerance']} "
          f"in every cell. {g['cells']} cells (model x weighting x alpha x loss), n = "
          f"{g['n_calibration_episodes']} calibration episodes per split"
          + (f", {g['infeasible']} cells below the floor 1/(n+1) left out" if g["infeasible"]
             else "")
          + f": largest realised risk - alpha {g['worst_excess']:+.4f} ({w['model']} "
          f"{w['weighting']}, alpha {w['alpha']:g}, {w['loss']}) -> "
          + ("met." if g["holds"] else "NOT met."))
    parts, cs_wins, cb_wins, unclear = [], 0, 0, 0
    for model, by_alpha in f["winners"].items():
        cells = []
        for a, v in by_alpha.items():
            if float(a) >= silent.get(model, float("inf")):
                cells.append(f"alpha {a}: met by never alerting (risk "
                             f"{silent[model]:.3f})")
                continue
            best = v["winner"]
            cells.append(f"alpha {a}: {best} (FPR {v['fpr'][best]:.3f}, lowest on "
                         f"{v['share']:.0%} of splits{'' if v['clear'] else ', not clear'})")
            if not v["clear"]:
                unclear += 1
            elif best == "class_balanced":
                cb_wins += 1
            else:
                cs_wins += 1
        parts.append(f"{model}: " + "; ".join(cells))
    ev += (" False alarms at equal guaranteed risk (loss missed_cost; a weighting wins an "
           "alpha clearly if its FPR is below every other weighting's of that model on >= 95 "
           "% of the shared splits; alphas at or above the risk of never alerting are met by "
           f"silence and not compared): cost-sensitive training wins {cs_wins} (model, "
           f"alpha) cells clearly, class-balanced training {cb_wins}, {unclear} have no clear "
           "winner. " + " | ".join(parts) + ". Verdict rule: holds if the guarantee is met "
           "and only cost-sensitive weightings win clearly; holds partly if it is met and "
           "the false-alarm comparison is mixed or favours class-balanced training.")
    status = ("does not hold" if not g["holds"] else
              "holds" if cs_wins > 0 and cb_wins == 0 else "holds partly")
    return _v(status, claim, ev)


CLAIMS: tuple[Callable[[dict], dict | None], ...] = (
    _claim_fixed, _claim_adaptive, _claim_matched, _claim_folds, _claim_coef, _claim_collision,
    _claim_lambda, _claim_ratio, _claim_uci, _claim_architecture, _claim_strata,
    _claim_importance, _claim_floors, _claim_closed_loop, _claim_guarantee)


def verdicts(results: dict[str, dict]) -> list[dict[str, str]]:
    """One verdict per claim whose analyses are in ``results``."""
    return [v for c in CLAIMS if (v := c(results)) is not None]


# ---------------------------------------------------------------- the report


def render(results: dict[str, dict], meta: dict[str, Any], figure_dir: str) -> str:
    """The whole report as Markdown; figures are linked under ``figure_dir``."""
    out = ["# Reproduction of Ferzana, *Adaptive Cost-Sensitive Machine Learning for "
           "Autonomous Robot Navigation Failure Prediction*", "",
           f"Generated by `{meta['command']}` (profile `{meta['profile']}`, seed "
           f"{meta['seed']}, {meta['n_folds']} folds). Do not edit by hand.", "",
           "Each cell: **ours** ± std over folds (paper value, Δ = ours - paper). Missed "
           "costs are per test fold. Where the paper gives no value the cell has ours only. "
           "Every table with a recall gain has the FPR beside it and the two trivial rows "
           "(predict all positive, predict all negative). Deviations from the paper's method "
           "are listed in `docs/deviations.md`.", ""]
    vs = verdicts(results)
    if vs:
        out += [GAIN_RULE, ""]
        out += ["## Verdicts on the paper's claims", "",
                "| claim | verdict | evidence (ours vs paper) |", "|---|---|---|"]
        out += [f"| {v['claim']} | **{v['status']}** | {v['evidence']} |" for v in vs]
        out.append("")
    for name, title in SECTIONS:
        if name not in results:
            continue
        res = results[name]
        out += [f"## {title}", ""]
        for t in res.get("tables", {}).values():
            out += [markdown_table(t), ""]
        for fig in res.get("figures", []):
            out += [f"![{fig}]({figure_dir}/{fig})", ""]
    out += ["## Run time and memory", "",
            "| analysis | wall s when computed | fit + predict s of the cross-validations it "
            "uses | reused from the store |", "|---|---|---|---|"]
    for name, _ in SECTIONS:
        if name in results:
            r = results[name]
            out.append(f"| {name} | {r.get('seconds', float('nan')):.1f} | "
                       f"{r.get('cv_seconds', 0.0):.1f} | "
                       f"{'yes' if r.get('reused') else 'no'} |")
    out += ["", "Cross-validations are shared through the store, so an analysis computed "
            "after another one found its runs ready: its wall time is then short, while the "
            "third column keeps what those runs cost when they were first trained "
            "(shared runs count in every analysis that uses them).",
            "", f"This invocation took {meta['wall_s']:.0f} s with a peak resident memory "
            f"of {meta['peak_rss_mb']:,.0f} MB on {meta['machine']}.", ""]
    return "\n".join(out)
