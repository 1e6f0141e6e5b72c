"""The verdicts on the paper's claims: scientific judgments, each with its rule.

Every claim reads our figures from the analyses' results and the paper's from
:mod:`study.paper` (no paper value is typed here), and says whether it *holds*,
*holds partly*, *does not hold*, is an *operating-point effect* or was *not
tested*, with the evidence. :data:`GAIN_RULE` is how a recall gain is judged;
each claim's own rule is in its code and, where it is not obvious, in its
evidence text. Verdicts are recomputed from the stored results on every
report, so changing a rule never recomputes an analysis.

Each claim belongs to the analysis whose facts it judges: the registry
(:data:`study.analyses.REGISTRY`) carries it beside that analysis, and
:func:`study.analyses.verdicts` asks them in report order. The report
(:mod:`navfail.report`) only renders what they return.
"""

from __future__ import annotations

from itertools import pairwise

from study import paper
from study.analyses import frontier
from study.claims import rule_changes, rule_text, tolerance


def _g(results: dict, analysis: str) -> dict | None:
    r = results.get(analysis)
    return None if r is None else r.get("facts")


def _v(status: str, claim: str, evidence: str) -> dict[str, str]:
    return {"status": status, "claim": claim, "evidence": evidence}


#: How a claimed gain is judged, printed above the verdicts (``claims.yaml``).
GAIN_RULE = rule_text("gain")

#: Every change to a verdict rule made after that rule had given a verdict (the
#: ``rule_changes`` of ``claims.yaml``): the report prints them.
RULE_CHANGES: list[dict[str, str]] = rule_changes()


def _apply_rule(status: str, ev: str, cmp: dict | None, name: str) -> tuple[str, str]:
    """The continuous-frontier rule (:data:`GAIN_RULE`) on ``cmp``, an
    :func:`~study.analyses.frontier.at_method_fpr` comparison."""
    if status == "does not hold":
        return status, ev
    if cmp is None:
        return "not tested", (f"{ev}; the comparison at {name}'s own FPR is not in these "
                              "results, so the gain rule cannot be applied")
    ev = f"{ev}; {frontier.describe(cmp, name)}"
    return ("operating-point effect" if cmp["kind"] == frontier.OPERATING_POINT
            else status), ev


def _kept(raw: float, cmp: dict | None) -> str:
    """How much of a gain at threshold 0.5 remains at the method's own FPR."""
    if cmp is None:
        return ""
    return (f"; of the HSR gain {raw:+.3f} at threshold 0.5, {cmp['d_recall']['diff']:+.3f} "
            "remains against class-balanced training at the same FPR")


def _at_fpr(R: dict, analysis: str, key: str) -> dict | None:
    return ((_g(R, analysis) or {}).get("at_method_fpr") or {}).get(key)


def claim_fixed(R: dict) -> dict | None:
    f = _g(R, "ablation")
    if f is None:
        return None
    cb, fx = f["class_balanced"], f["fixed"]
    up = fx["hsr"] > cb["hsr"] and fx["missed_cost"] < cb["missed_cost"]
    pcb, pfx = paper.TABLE4["class_balanced"], paper.TABLE4["fixed"]
    close = abs(fx["fpr"] - pfx["fpr"]) <= tolerance("fixed", "fpr_gap")
    ev = (f"LR HSR {cb['hsr']:.3f} -> {fx['hsr']:.3f} (paper {pcb['hsr']:.3f} -> "
          f"{pfx['hsr']:.3f}), missed cost {cb['missed_cost']:,.0f} -> "
          f"{fx['missed_cost']:,.0f} (paper {pcb['missed_cost']:,.0f} -> "
          f"{pfx['missed_cost']:,.0f}), at FPR {cb['fpr']:.3f} -> {fx['fpr']:.3f} (paper "
          f"{pcb['fpr']:.3f} -> {pfx['fpr']:.3f}); HSR - FPR "
          f"{cb['hsr'] - cb['fpr']:+.3f} -> {fx['hsr'] - fx['fpr']:+.3f}")
    status = "holds" if up and close else "holds partly" if up else "does not hold"
    if up and not close:
        ev += "; the direction holds but the gain is bought at a far higher false-alarm rate"
    cmp = _at_fpr(R, "matched_fpr", "fixed")
    status, ev = _apply_rule(status, ev, cmp, "fixed")
    ev += _kept(fx["hsr"] - cb["hsr"], cmp) if status != "does not hold" else ""
    return _v(status, f"Fixed weighting raises LR high-severity recall from {pcb['hsr']:.3f} "
              f"to {pfx['hsr']:.3f} and cuts missed consequence cost from "
              f"{pcb['missed_cost']:,.0f} to {pfx['missed_cost']:,.0f}.", ev)


def claim_adaptive(R: dict) -> dict | None:
    f = _g(R, "ablation")
    if f is None:
        return None
    fx, ad = f["fixed"], f["adaptive"]
    pad = paper.TABLE4["adaptive"]
    up = ad["hsr"] > fx["hsr"] and ad["missed_cost"] < fx["missed_cost"]
    ev = (f"adaptive HSR {ad['hsr']:.3f} (paper {pad['hsr']:.3f}), missed cost "
          f"{ad['missed_cost']:,.0f} (paper {pad['missed_cost']:,.0f}), FPR {ad['fpr']:.3f} "
          f"(paper {pad['fpr']:.3f}); fixed HSR {fx['hsr']:.3f}, missed "
          f"{fx['missed_cost']:,.0f}; adaptive HSR - FPR {ad['hsr'] - ad['fpr']:+.3f}")
    near_trivial = ad["hsr"] - ad["fpr"] < tolerance("adaptive", "trivial_lift")
    if near_trivial:
        ev += " (close to the trivial rule that alerts on the same share at random)"
    status = ("does not hold" if not up else "holds partly" if near_trivial or
              abs(ad["hsr"] - pad["hsr"]) > tolerance("adaptive", "paper_gap")
              else "holds")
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
    status, ev = _apply_rule(status, ev, _at_fpr(R, "matched_fpr", "adaptive"), "adaptive")
    return _v(status, f"The adaptive extension reaches HSR {pad['hsr']:.3f} and missed cost "
              f"{pad['missed_cost']:,.0f}.", ev)


def claim_matched(R: dict) -> dict | None:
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
    p5 = paper.TABLE5
    ev = "; ".join(parts) + (f" (paper {p5['adaptive']['hsr']:.3f} vs {p5['fixed']['hsr']:.3f} "
                             f"at {p5['fixed']['fpr']:.3f})")
    modest = tolerance("matched", "modest")
    if all(0 <= d <= modest for d in ds):
        status = "holds"
    elif all(-modest <= d <= modest for d in ds):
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
              f"adaptive weighting is modest ({p5['adaptive']['hsr']:.3f} vs "
              f"{p5['fixed']['hsr']:.3f}): most of the gain is a more conservative operating "
              "point.", ev)


def claim_folds(R: dict) -> dict | None:
    f = _g(R, "paired")
    if f is None:
        return None
    n = len(f["deltas"]["hsr"])
    both = sum(h > 0 and m < 0 for h, m in zip(f["deltas"]["hsr"], f["deltas"]["missed_cost"],
                                               strict=True))
    b = f["bootstrap"]

    def span(metric: str) -> list[float]:  # the paper's per-fold range (Table 6)
        return sorted(row[metric] for row in paper.TABLE6.values())

    (h0, *_, h1), (m0, *_, m1), (f0, *_, f1) = span("hsr"), span("missed_cost"), span("fpr")
    ev = (f"adaptive beats fixed on HSR and missed cost in {both}/{n} folds; mean ΔHSR "
          f"{f['hsr']['mean']:+.3f} (95 % CI {b['hsr']['lo']:+.3f} to {b['hsr']['hi']:+.3f}; "
          f"paper {h0:+.3f} to {h1:+.3f}), Δmissed {f['missed_cost']['mean']:+,.0f} per fold "
          f"(CI {b['missed_cost']['lo']:+,.0f} to {b['missed_cost']['hi']:+,.0f}; paper "
          f"{m1:+,.0f} to {m0:+,.0f}), ΔFPR {f['fpr']['mean']:+.3f} (CI {b['fpr']['lo']:+.3f} "
          f"to {b['fpr']['hi']:+.3f}; paper {f0:+.3f} to {f1:+.3f}); paired t p = "
          f"{f['hsr']['t_p']:.2g} for HSR")
    status = "holds" if both == n else "holds partly" if both >= n / 2 else "does not hold"
    return _v(status, "The effect is consistent across all five folds.", ev)


def claim_coef(R: dict) -> dict | None:
    f = _g(R, "robustness")
    if f is None:
        return None
    s = f["scales"]
    hs = [x["hsr"] for x in s]
    fp = [x["fpr"] for x in s]
    mono = all(b >= a - tolerance("coef", "fpr_step_slack") for a, b in pairwise(fp))
    span = max(hs) - min(hs)
    p7 = [paper.TABLE7[k] for k in sorted(paper.TABLE7)]
    ev = (f"HSR {min(hs):.3f}-{max(hs):.3f} over scales {s[0]['scale']:g}x-{s[-1]['scale']:g}x "
          f"(paper {min(r['hsr'] for r in p7):.3f}-{max(r['hsr'] for r in p7):.3f}); FPR "
          f"{fp[0]:.3f} -> {fp[-1]:.3f} ({'monotone' if mono else 'not monotone'}; paper "
          f"{p7[0]['fpr']:.3f} -> {p7[-1]['fpr']:.3f})")
    status = ("holds" if span <= tolerance("coef", "stable_span") and mono
              else "holds partly" if span <= tolerance("coef", "partial_span")
              else "does not hold")
    return _v(status, "Results are stable across a threefold span of context coefficients.", ev)


def claim_collision(R: dict) -> dict | None:
    f = _g(R, "collision")
    if f is None:
        return None
    cb, fx, ad = f["class_balanced"], f["fixed"], f["adaptive"]
    rec = [cb["collision_recall"], fx["collision_recall"], ad["collision_recall"]]
    mis = [cb["missed_collision_cost"], fx["missed_collision_cost"],
           ad["missed_collision_cost"]]
    mono = rec[0] <= rec[1] <= rec[2] and mis[0] >= mis[1] >= mis[2]
    p9 = [paper.TABLE9[k] for k in ("class_balanced", "fixed", "adaptive")]

    def seq(metric: str, spec: str, sep: str = " -> ") -> str:
        return sep.join(format(r[metric], spec) for r in p9)

    ev = (f"collision recall {rec[0]:.3f} -> {rec[1]:.3f} -> {rec[2]:.3f} (paper "
          f"{seq('collision_recall', '.3f')}), missed collision cost {mis[0]:,.0f} -> "
          f"{mis[1]:,.0f} -> {mis[2]:,.0f} per fold (paper "
          f"{seq('missed_collision_cost', ',.0f')}), FPR {cb['fpr']:.3f} / {fx['fpr']:.3f} / "
          f"{ad['fpr']:.3f} (paper {seq('fpr', '.3f', ' / ')}); "
          f"{f['n_collision_windows']:,} cost-25 windows (paper "
          f"{paper.COLLISION_WINDOWS['collision_windows']:,})")
    up = rec[2] > rec[0] and mis[2] < mis[0]
    status = "holds" if mono else "holds partly" if up else "does not hold"
    spread = f.get("collision_recall_std") or {}
    noise = max(spread.get("fixed") or 0.0, spread.get("adaptive") or 0.0)
    if status == "holds" and rec[2] - rec[1] < noise:
        status = "holds partly"
        ev += (f"; fixed -> adaptive ({rec[2] - rec[1]:+.3f}) is inside fold noise "
               f"(std over folds up to {noise:.3f})")
    # each weighting's collision recall against class-balanced at its own FPR
    if status != "does not hold":
        cmps = {c: _at_fpr(R, "collision", f"{c}/collision") for c in ("fixed", "adaptive")}
        if any(v is None for v in cmps.values()):
            status = "not tested"
            ev += ("; the comparisons at each weighting's own FPR are not in these results, "
                   "so the gain rule cannot be applied")
        else:
            ev += "".join(f"; {frontier.describe(v, c)}" for c, v in cmps.items())
            gains = sum(v["kind"] == frontier.RANKING_GAIN for v in cmps.values())
            status = (status if gains == 2 else "holds partly" if gains == 1
                      else "operating-point effect")

    return _v(status, "On the collision-inclusive data collision recall rises "
              f"{p9[0]['collision_recall']:.3f} -> {p9[1]['collision_recall']:.3f} (fixed) -> "
              f"{p9[2]['collision_recall']:.3f} (adaptive) and missed collision cost falls "
              f"{p9[0]['missed_collision_cost']:,.0f} -> {p9[2]['missed_collision_cost']:,.0f}, "
              f"at FPR {p9[1]['fpr']:.3f} and {p9[2]['fpr']:.3f}.", ev)


def claim_lambda(R: dict) -> dict | None:
    f = _g(R, "sensitivity")
    if f is None:
        return None
    lam = f["lambda"]
    hs, f1 = [x["hsr"] for x in lam], [x["f1"] for x in lam]
    slack = tolerance("lambda", "step_slack")
    up = all(b >= a - slack for a, b in pairwise(hs))
    down = all(b <= a + slack for a, b in pairwise(f1))
    (l0, a), (l1, z) = min(paper.LAMBDA_SWEEP.items()), max(paper.LAMBDA_SWEEP.items())
    ev = (f"lambda {lam[0]['lambda']:g} -> {lam[-1]['lambda']:g}: HSR {hs[0]:.3f} -> "
          f"{hs[-1]:.3f} (paper {a['hsr']:.3f} -> {z['hsr']:.3f}), F1 {f1[0]:.3f} -> "
          f"{f1[-1]:.3f} (paper {a['f1']:.3f} -> {z['f1']:.3f}), FPR {lam[0]['fpr']:.3f} -> "
          f"{lam[-1]['fpr']:.3f}")
    status = "holds" if up and down else "holds partly" if hs[-1] > hs[0] else "does not hold"
    return _v(status, f"As lambda rises from {l0:g} to {l1:g}, HSR rises monotonically while "
              "F1 falls: lambda is a safety dial.", ev)


def claim_ratio(R: dict) -> dict | None:
    f = _g(R, "sensitivity")
    if f is None:
        return None
    mild = next((x for x in f["cost_ratio"] if x["ratio"] == "1:2:5"), None)
    if mild is None:
        return None
    ev = (f"1:2:5 reaches HSR {mild['hsr']:.3f} (paper {paper.COST_RATIO[(1, 2, 5)]['hsr']:.3f})"
          f" at FPR {mild['fpr']:.3f}, against class-balanced {f['baseline_hsr']:.3f} (paper "
          f"{paper.TABLE2[('lr', 'standard')]['hsr']:.3f})")
    gain = mild["hsr"] - f["baseline_hsr"]
    status = ("holds" if gain >= tolerance("ratio", "min_gain") else "holds partly"
              if gain > 0 else "does not hold")
    cmp = _at_fpr(R, "sensitivity", "1:2:5")
    status, ev = _apply_rule(status, ev, cmp, "1:2:5")
    ev += _kept(gain, cmp) if status != "does not hold" else ""
    return _v(status, "Even the mildest cost ratio (1:2:5) lifts HSR well above the "
              "standard baseline.", ev)


def claim_uci(R: dict) -> dict | None:
    f = _g(R, "uci")
    if f is None or "lr/cost_sensitive/stratified" not in f:
        return None
    s, c = f["lr/standard/stratified"], f["lr/cost_sensitive/stratified"]
    b = f["lr/cost_sensitive/blocked"]
    ps, pc = paper.TABLE3[("lr", "standard")], paper.TABLE3[("lr", "cost_sensitive")]
    ev = (f"stratified folds: LR HSR {s['hsr']:.3f} -> {c['hsr']:.3f} (paper {ps['hsr']:.3f} "
          f"-> {pc['hsr']:.3f}), F1 {s['f1']:.3f} -> {c['f1']:.3f} (paper {ps['f1']:.3f} -> "
          f"{pc['f1']:.3f}), FPR {s['fpr']:.3f} -> "
          f"{c['fpr']:.3f}; blocked folds: HSR {f['lr/standard/blocked']['hsr']:.3f} -> "
          f"{b['hsr']:.3f}, F1 {f['lr/standard/blocked']['f1']:.3f} -> {b['f1']:.3f}")
    perfect, better = c["hsr"] >= tolerance("uci", "perfect_hsr"), c["f1"] > s["f1"]
    near_trivial = c["hsr"] - c["fpr"] < tolerance("uci", "trivial_lift")
    trivial_tol = tolerance("uci", "trivial_tolerance")
    status = ("holds" if perfect and better and not near_trivial
              else "holds partly" if c["hsr"] > s["hsr"] else "does not hold")
    if near_trivial:
        ev += (f"; but at FPR {c['fpr']:.3f} cost-sensitive LR alerts on almost every window: "
               f"HSR - FPR {c['hsr'] - c['fpr']:+.3f}, close to the predict-all-positive rule")
    triv = f.get("all_positive/stratified")
    if triv is not None:
        ev += (f"; that trivial rule itself scores F1 {triv['f1']:.3f}, HSR {triv['hsr']:.3f}, "
               f"CW-F1 {triv['cw_f1']:.3f} on the stratified folds (paper's cost-sensitive LR: "
               f"{pc['f1']:.3f}, {pc['hsr']:.3f}, {pc['cw_f1']:.3f})")
        same = all(abs(c[m] - triv[m]) <= trivial_tol for m in ("f1", "hsr", "cw_f1"))
        if same and status != "does not hold":
            status = "operating-point effect"
            ev += (f"; cost-sensitive LR's F1, HSR and CW-F1 are each within "
                   f"{trivial_tol} of that rule's, which is any model at threshold 0: "
                   "the gain is the operating point")
    return _v(status, "On the real SCITOS G5 data cost-sensitive LR reaches perfect HSR while "
              "improving F1.", ev)


def claim_importance(R: dict) -> dict | None:
    f = _g(R, "importance")
    if not f:
        return None
    pi = paper.FEATURE_IMPORTANCE
    parts, top2, one = [], [], []
    for key, v in f.items():  # every tree model under both trainings
        r, imp = v["rank"], v["importance"]
        parts.append(f"{key}: min_range_current rank {r['min_range_current']} "
                     f"({imp['min_range_current']:.3f}), sensor_noise rank "
                     f"{r['sensor_noise']} ({imp['sensor_noise']:.3f}), top three "
                     f"{', '.join(v['top'][:3])}")
        top2.append({r["min_range_current"], r["sensor_noise"]} == {1, 2})
        one.append(min(r["min_range_current"], r["sensor_noise"]) <= 3)
    ev = ("; ".join(parts) + f" (paper: {pi['min_range_current']:.3f} and "
          f"{pi['sensor_noise']:.3f}, the top two)")
    status = ("holds" if all(top2) else "holds partly" if any(one) else "does not hold")
    return _v(status, "The dominant features are current minimum range "
              f"({pi['min_range_current']:.3f}) and sensor noise level "
              f"({pi['sensor_noise']:.3f}).", ev)


def claim_architecture(R: dict) -> dict | None:
    f = _g(R, "models")
    if f is None:
        return None
    names = dict.fromkeys(m.split("/")[0] for m in f if "/" in m)  # in table order
    gains = {m: f[f"{m}/cost_sensitive"]["hsr"] - f[f"{m}/standard"]["hsr"] for m in names}
    if not {"lr", "xgb"} <= set(gains):
        return None
    order = sorted(gains, key=gains.get, reverse=True)
    t2 = paper.TABLE2
    pg = {m: t2[(m, "cost_sensitive")]["hsr"] - t2[(m, "standard")]["hsr"] for m in ("lr", "xgb")}
    ev = "HSR gain of cost-sensitive training: " + ", ".join(
        f"{m} {gains[m]:+.3f}" for m in order) + (f" (paper: lr {pg['lr']:+.3f} ... xgb "
                                                  f"{pg['xgb']:+.3f})")
    cont = f.get("at_method_fpr") or {}
    if not {"lr", "xgb"} <= set(cont):
        return _v("not tested", "Cost-sensitive training helps LR most and XGBoost least.",
                  f"{ev}; the comparisons at each cost-sensitive model's own FPR are not in "
                  "these results, so the gain rule cannot be applied")
    # the help of cost-sensitive training: its HSR gain at its own FPR (GAIN_RULE)
    matched = {m: cont[m]["d_recall"] for m in cont}
    order = sorted(matched, key=lambda m: matched[m]["diff"], reverse=True)
    ev += ("; at each cost-sensitive model's own FPR, against the class-balanced model "
           "read off the same test folds' ROC curves: " + ", ".join(
               f"{m} {matched[m]['diff']:+.3f} (95 % CI {matched[m]['lo']:+.3f} to "
               f"{matched[m]['hi']:+.3f}, FPR {cont[m]['target_fpr']:.3f})" for m in order))
    status = ("holds" if order[0] == "lr" and order[-1] == "xgb" else "holds partly"
              if order[0] == "lr" or order[-1] == "xgb" else "does not hold")
    if not any(cont[m]["kind"] == frontier.RANKING_GAIN for m in cont):
        status = "operating-point effect"
        ev += ("; no model gains at matched FPR, so the order is one of operating points, "
               "not of help")
    elif cont["lr"]["kind"] != frontier.RANKING_GAIN and status != "does not hold":
        status = "holds partly"
        ev += "; the LR's own gain at matched FPR is inside its interval"
    return _v(status, "Cost-sensitive training helps LR most and XGBoost least.", ev)


#: How a learned model is judged against the hand rules offline (``claims.yaml``).
RULES_RULE = rule_text("rules")


def claim_rules(R: dict) -> dict | None:
    f = (_g(R, "models") or {}).get("matched_hsr")
    if not f or not f["rules"] or not f["models"]:
        return None
    wins, parts = [], []
    for fpr in (f"{x:g}" for x in f["fprs"]):
        def mean(d: dict, fpr: str = fpr) -> float:
            return sum(d[fpr]) / len(d[fpr])

        best_m = max(f["models"], key=lambda k: mean(f["models"][k]))
        best_r = max(f["rules"], key=lambda k: mean(f["rules"][k]))
        m, r = f["models"][best_m][fpr], f["rules"][best_r][fpr]
        above = sum(a > b for a, b in zip(m, r, strict=True))
        wins.append(above == len(m))
        parts.append(f"at FPR {fpr}: {best_m} HSR {mean(f['models'][best_m]):.3f} vs "
                     f"{best_r} {mean(f['rules'][best_r]):.3f} (higher on {above} of "
                     f"{len(m)} folds)")
    ev = "; ".join(parts)
    base, clr = f["models"].get("lr/standard"), f["rules"].get("rule_clearance")
    if base and clr:
        ev += ("; the paper's baseline (class-balanced LR) against the clearance rule: "
               + ", ".join(f"{x} {sum(base[x]) / len(base[x]):.3f} vs "
                           f"{sum(clr[x]) / len(clr[x]):.3f}" for x in base))
    status = ("holds" if all(wins) else "holds partly" if any(wins) else "does not hold")
    return _v(status, "Beyond the paper: offline, a learned model catches more high-severity "
              "windows than the best hand rule at the same false-alarm rate.",
              ev)


def _ratio(ours: float, theirs: float) -> str:
    return f"{ours / theirs:.2f}x" if theirs > 0 else "n/a"


def claim_strata(R: dict) -> dict | None:
    f = _g(R, "strata")
    if f is None:
        return None
    d = {k: v["d_hsr"] for k, v in f.items()}
    checks = [d["proximity/low"] > d["proximity/high"], d["sensing/low"] > d["sensing/high"],
              d["velocity/high"] > d["velocity/low"]]
    pd = {k: v["d_hsr"] for k, v in paper.TABLE8.items()}
    ev = ", ".join(f"{k} ΔHSR {v:+.3f}" for k, v in d.items()) + " (paper " + ", ".join(
        f"{var} {pd[(var, 'low')]:+.3f} / {pd[(var, 'high')]:+.3f}"
        for var in ("proximity", "velocity", "sensing")) + ")"
    # the paper's gains in the bands it highlights: proximity low, sensing low, velocity high
    big = all(d[k] >= tolerance("strata", k.replace("/", "_"))
              for k in ("proximity/low", "sensing/low", "velocity/high"))
    status = ("holds" if all(checks) and big else "holds partly" if any(checks)
              else "does not hold")
    if all(checks) and not big:
        ev += ("; the pattern holds, but not the size: in the bands the paper highlights "
               "our gains are " + ", ".join(
                   f"{k} {_ratio(d[k], pd[tuple(k.split('/'))])}" for k in
                   ("proximity/low", "sensing/low", "velocity/high")) + " the paper's")
    return _v(status, "Adaptive gains are largest in the low-risk proximity and sensing bands "
              "and in the high-velocity band.", ev)


def claim_floors(R: dict) -> dict | None:
    """The simulator's floors on the default scenario (means over layout seeds)."""
    f = (_g(R, "scenarios") or {}).get("default")
    if not f or "lr/class_balanced" not in f:
        return None
    cb, fx = f["lr/class_balanced"], f.get("lr/fixed")
    tree = next((v for k, v in f.items() if k.endswith("/class_balanced")
                 and not k.startswith("lr/")), None)
    T = {k: tolerance("floors", k) for k in ("lr_auroc", "lr_hsr", "lr_fpr", "fixed_hsr",
                                              "fixed_fpr", "tree_auroc")}
    checks = [(f"LR class-balanced AUROC >= {T['lr_auroc']:.2f}", cb["auroc"] >= T["lr_auroc"],
               f"{cb['auroc']:.3f}"),
              (f"LR class-balanced HSR >= {T['lr_hsr']:.2f} at FPR <= {T['lr_fpr']:.2f}",
               cb["hsr"] >= T["lr_hsr"] and cb["fpr"] <= T["lr_fpr"],
               f"HSR {cb['hsr']:.3f} at FPR {cb['fpr']:.3f}")]
    if fx is not None:
        checks.append((f"LR fixed HSR >= {T['fixed_hsr']:.2f} at FPR <= {T['fixed_fpr']:.2f}",
                       fx["hsr"] >= T["fixed_hsr"] and fx["fpr"] <= T["fixed_fpr"],
                       f"HSR {fx['hsr']:.3f} at FPR {fx['fpr']:.3f}"))
    if tree is not None:
        checks.append((f"tree model (class-balanced) AUROC >= {T['tree_auroc']:.2f}",
                       tree["auroc"] >= T["tree_auroc"], f"{tree['auroc']:.3f}"))
    met = sum(ok for _, ok, _ in checks)
    ev = "; ".join(f"{name}: {val} ({'met' if ok else 'not met'})" for name, ok, val in checks)
    ev += (". The number of maps and the controller's gains were set by rules on label "
           "statistics only; sharing maps at all was chosen to approach the paper's tree "
           "AUROC (docs/simulator.md, 'Why maps are shared at all'); section 14 shows "
           "what each simulator setting changes.")
    status = ("holds" if met == len(checks) else "holds partly" if met else "does not hold")
    return _v(status, "(Beyond the paper) The default scenario reaches the simulator floors "
              "of the shared-maps scenario (means over layout seeds).", ev)


def claim_closed_loop(R: dict) -> dict | None:
    f = _g(R, "closed_loop")
    if f is None or "verdict" not in f or "status" not in f["verdict"]:
        return None
    v = f["verdict"]
    return _v(v["status"], "(Beyond the paper) In the closed loop, on maps no monitor "
              "trained on, a learned monitor has fewer episodes in contact than the best "
              "hand rule at the same success-rate floor.", v["text"])


def claim_closed_loop_families(R: dict) -> dict | None:
    f = _g(R, "families")
    if f is None or "verdict" not in f:
        return None
    v = f["verdict"]
    return _v(v["status"], "(Beyond the paper) In at least one hazard family a clearance "
              "rule cannot see, a learned monitor succeeds more often than the best hand "
              "rule with no more contacts, and not in the odometry-drift control.", v["text"])


def claim_guarantee(R: dict) -> dict | None:
    f = _g(R, "guarantees")
    if f is None:
        return None
    g = f["guarantee"]
    claim = ("(Beyond the paper) Conformal risk control keeps the mean realised missed-cost "
             "risk at or below alpha, for every model and weighting.")
    if not g["cells"]:
        return _v("not tested", claim, f"every alpha is below the floor of n = "
                  f"{g['n_calibration_episodes']} calibration episodes")
    w = g["worst"]
    ev = (f"{g['cells']} cells (model x weighting x alpha x loss), n = "
          f"{g['n_calibration_episodes']} calibration episodes per split"
          + (f", {g['infeasible']} cells below the floor 1/(n+1) left out" if g["infeasible"]
             else "")
          + f": largest realised risk - alpha {g['worst_excess']:+.4f} ({w['model']} "
          f"{w['weighting']}, alpha {w['alpha']:g}, {w['loss']})")
    ok = g["worst_excess"] <= tolerance("guarantee", "tolerance")
    return _v("holds" if ok else "does not hold", claim, ev)


def claim_guarantee_false_alarms(R: dict) -> dict | None:
    f = _g(R, "guarantees")
    if f is None or "cost_sensitive_against_class_balanced" not in f:
        return None
    claim = ("(Beyond the paper) At equal guaranteed risk, cost-sensitive training pays "
             "fewer false alarms than class-balanced training.")
    share = tolerance("guarantee_false_alarms", "win_share")
    silent = {}
    for r in R["guarantees"].get("tidy", {}).get("crc", {}).get("records", []):
        if r["loss"] == "missed_cost":  # the loss the comparison reads
            silent[r["model"]] = r["risk_no_alert"]
    parts, wins = [], {"cost_sensitive": 0, "class_balanced": 0, None: 0}
    for model, by_alpha in f["cost_sensitive_against_class_balanced"].items():
        cells = []
        for a, v in by_alpha.items():
            if float(a) >= silent.get(model, float("inf")):
                cells.append(f"alpha {a}: met by never alerting (risk "
                             f"{silent[model]:.3f})")
                continue
            winner = ("cost_sensitive" if v["cost_sensitive_share"] >= share else
                      "class_balanced" if v["class_balanced_share"] >= share else None)
            wins[winner] += 1
            who = {"cost_sensitive": v["cost_sensitive"], "class_balanced": "class-balanced",
                   None: "no clear winner"}[winner]
            cells.append(f"alpha {a}: {v['cost_sensitive']} FPR "
                         f"{v['fpr_cost_sensitive']:.3f} vs class-balanced "
                         f"{v['fpr_class_balanced']:.3f} (fewer on "
                         f"{v['cost_sensitive_share']:.0%} / {v['class_balanced_share']:.0%} "
                         f"of splits): {who}")
        parts.append(f"{model}: " + "; ".join(cells))
    compared = sum(wins.values())
    ev = (f"Cost-sensitive training wins {wins['cost_sensitive']} of {compared} compared "
          f"(model, alpha) cells clearly, class-balanced training {wins['class_balanced']}, "
          f"{wins[None]} have no clear winner. " + " | ".join(parts))
    if not compared:
        return _v("not tested", claim, ev)
    cs, cb = wins["cost_sensitive"], wins["class_balanced"]
    status = ("holds" if cs and not cb else "holds partly" if cs and cb else "does not hold")
    return _v(status, claim, ev)


def _exceeding(worst: float, delta: float, name: str) -> str:
    slack = tolerance(name, "slack")
    return ("holds" if worst <= delta else "holds partly" if worst <= delta + slack
            else "does not hold")


def claim_ltt(R: dict) -> dict | None:
    f = (_g(R, "guarantees") or {}).get("ltt")
    if not f:
        return None
    d, w = f["delta"], f["worst"]
    claim = ("(Beyond the paper) Learn-then-Test keeps the realised missed-cost risk at or "
             f"below alpha on at least 1 - delta = {1 - d:g} of the calibration draws, for "
             "every model and weighting.")
    crc = ("" if f["crc_exceed_share_max"] is None else
           f"; conformal risk control, whose guarantee holds in expectation, exceeds alpha "
           f"on {f['crc_exceed_share_mean']:.0%} of the splits on average and up to "
           f"{f['crc_exceed_share_max']:.0%}")
    ev = (f"delta = {d:g}; {f['cells']} cells: the largest share of exceeding splits "
          f"{w['ltt_exceed_share']:.3f} ({w['model']} {w['weighting']}, alpha "
          f"{w['alpha']:g}, {w['loss']})" + crc)
    return _v(_exceeding(w["ltt_exceed_share"], d, "ltt"), claim, ev)


#: The rule of :func:`claim_tuned_threshold` (``claims.yaml``).
TUNED_RULE = rule_text("tuned_threshold")


def claim_tuned_threshold(R: dict) -> dict | None:
    f = _g(R, "tuned_threshold")
    if not f or not f.get("models"):
        return None
    claim = (f"(Beyond the paper) Weighting the loss ({f['weighting']}) beats the sceptic's "
             "baseline, log-loss training with a threshold tuned for the cost (missed label "
             f"cost + {f['fp_cost']:g} per false alarm) on calibration episodes, at equal "
             "false-positive rates.")
    won, lost, parts = [], [], []
    for m, c in f["models"].items():
        base, w, r = (c["sides"][s] for s in ("log_loss_tuned", "weighted_at_fpr",
                                               "rule_at_fpr"))
        d = w["d_hsr"]
        if d["lo"] > 0:
            won.append(m)
        elif d["hi"] < 0:
            lost.append(m)
        parts.append(f"{m}: log-loss tuned HSR {base['hsr']:.3f} at FPR {base['fpr']:.3f}, "
                     f"weighted {w['hsr']:.3f} at {w['fpr']:.3f} (difference {d['diff']:+.3f}, "
                     f"95 % CI {d['lo']:+.3f} to {d['hi']:+.3f}); the rule {r['hsr']:.3f} at "
                     f"{r['fpr']:.3f}")
    status = ("holds" if len(won) == len(f["models"]) else "does not hold" if not won
              else "holds partly")
    ev = (f"Weighted wins {len(won)} of {len(f['models'])} models "
          f"({', '.join(won) or 'none'}), the baseline {len(lost)} "
          f"({', '.join(lost) or 'none'}). " + "; ".join(parts))
    return _v(status, claim, ev)


#: The rules of :func:`claim_deployed_crc` and :func:`claim_deployed_ltt`
#: (``claims.yaml``). Both judge the threshold calibrated as ``scripts/train.py`` does (on
#: the calibration episodes' stride-3 windows) by the risk a monitor meets: per tick.
DEPLOYED_CRC_RULE = rule_text("deployed_crc")
DEPLOYED_LTT_RULE = rule_text("deployed_ltt")


def _deployed(R: dict, method: str) -> tuple[dict, list[dict]] | None:
    f = _g(R, "deployment")
    if not f:
        return None
    recs = [r for r in f["records"] if r["method"] == method]
    return (f, recs) if recs else None


def _deployed_cells(recs: list[dict]) -> str:
    return "; ".join(
        f"{r['weighting']} alpha {r['alpha']:g}: per tick {r['risk_ticks_mean']:.4f} "
        f"(se {r['risk_ticks_se']:.4f}, exceeding on {r['exceed_ticks']:.0%}), windows "
        f"{r['risk_windows_mean']:.4f} (exceeding on {r['exceed_windows']:.0%})"
        + (" (met by never alerting: that per-tick risk is "
           f"{r['risk_no_alert_ticks']:.4f})" if r["alpha"] >= r["risk_no_alert_ticks"]
           else "")
        for r in recs if r["calibrated_on"] == "windows")


def claim_deployed_crc(R: dict) -> dict | None:
    got = _deployed(R, "crc")
    if got is None:
        return None
    f, recs = got
    claim = (f"(Beyond the paper) As deployed (scripts/train.py calibration=crc, "
             f"{f['model']}: calibrated on held-out training episodes, scored on the test "
             "fold), conformal risk control keeps the mean risk per tick at or below alpha.")
    k = tolerance("deployed_crc", "se_multiple")
    w = [r for r in recs if r["calibrated_on"] == "windows"]
    over = [r for r in w if r["risk_ticks_mean"] > r["alpha"]]
    far = [r for r in w if r["risk_ticks_mean"] > r["alpha"] + k * r["risk_ticks_se"]]
    status = "holds" if not over else "holds partly" if not far else "does not hold"
    ev = (f"{w[0]['deployments']} deployments per cell; {len(over)} of {len(w)} cells above "
          "alpha per tick. " + _deployed_cells(w))
    return _v(status, claim, ev)


def claim_deployed_ltt(R: dict) -> dict | None:
    got = _deployed(R, "ltt")
    if got is None:
        return None
    f, recs = got
    d = f["delta"]
    claim = (f"(Beyond the paper) As deployed (scripts/train.py calibration=ltt "
             f"calibration.delta={d:g}, {f['model']}), Learn-then-Test keeps the risk per "
             f"tick at or below alpha on at least {1 - d:g} of the deployments.")
    w = [r for r in recs if r["calibrated_on"] == "windows"]
    worst = max(r["exceed_ticks"] for r in w)
    ev = (f"{w[0]['deployments']} deployments per cell; the largest exceeding share "
          f"{worst:.0%}. " + _deployed_cells(w))
    return _v(_exceeding(worst, d, "deployed_ltt"), claim, ev)
