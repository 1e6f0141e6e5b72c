"""The closed loop's verdict: its rules (``claims.yaml``, fixed before the first run of
the experiment they judge) and the judgment of the experiment's records by them."""

from __future__ import annotations

from typing import Any

from study.claims import rule_parts, tolerance
from study.closed_loop.lockstep import paired_difference
from study.report.closed_loop import WINNER_WORDS

#: The closed loop's verdict rules, fixed before the first run of the experiment that they
#: judge and printed before its first episode (``scripts/closed_loop.py``;
#: ``claims.yaml``).
CLOSED_LOOP_RULES = tuple(rule_parts("closed_loop"))


def _best(cands: list[dict], episodes: dict, pick, floor: float) -> dict | None:
    """The candidate with the fewest contacts on ``pick`` among those whose success rate
    on ``pick`` is at least ``floor`` (ties: higher success)."""
    best, key = None, None
    for r in cands:
        succ = float(episodes[f"{r['id']}/success"][pick].mean())
        if succ < floor - 1e-12:
            continue
        k = (float(episodes[f"{r['id']}/contact"][pick].sum()), -succ)
        if key is None or k < key:
            best, key = r, k
    return best


def _compare(a: dict | None, b: dict | None, episodes: dict, judge, n_boot: int,
             seed: int) -> dict[str, Any] | None:
    if a is None or b is None:
        return None
    ca, cb = (episodes[f"{r['id']}/contact"][judge] for r in (a, b))
    d = paired_difference(ca, cb, n_boot, seed)
    winner = "first" if d["hi"] < 0 else "second" if d["lo"] > 0 else "neither"
    return {**d, "winner": winner, "first": a["name"], "second": b["name"],
            "first_policy": a["policy"], "second_policy": b["policy"],
            "first_contacts": float(ca.sum()), "second_contacts": float(cb.sum()),
            "first_success": float(episodes[f"{a['id']}/success"][judge].mean()),
            "second_success": float(episodes[f"{b['id']}/success"][judge].mean())}


def closed_loop_verdict(records: list[dict], episodes: dict[str, Any], settings: Any,
                        adapt: dict | None = None) -> dict[str, Any]:
    """The closed loop judged by :data:`CLOSED_LOOP_RULES`, per map set and time limit:
    each family's best condition at each success-rate floor and the paired comparisons.
    ``episodes`` holds each record's per-episode contact and success (``<id>/contact``,
    ``<id>/success``); ``settings`` the floors, bootstrap size and seed."""
    import numpy as np

    groups = []
    for maps, limit in dict.fromkeys((r["maps"], r["max_steps"]) for r in records):
        grp = [r for r in records if r["maps"] == maps and r["max_steps"] == limit]
        n = len(episodes[f"{grp[0]['id']}/contact"])
        choose = np.arange(n) % 2 == 0
        judge = ~choose
        fam = {"learned": [r for r in grp if r["kind"] == "learned"],
               "rules": [r for r in grp if r["kind"] in ("rule", "none", "always")],
               "cost-sensitive": [r for r in grp if r["kind"] == "learned"
                                  and r["weighting"] != "class_balanced"],
               "class-balanced": [r for r in grp if r["kind"] == "learned"
                                  and r["weighting"] == "class_balanced"]}
        floors = []
        for f in settings.success_floors:
            best = {k: _best(v, episodes, choose, float(f)) for k, v in fam.items()}
            floors.append({
                "floor": float(f), "best": {k: None if v is None else v["name"] + ", "
                                            + v["policy"] for k, v in best.items()},
                "q1": _compare(best["learned"], best["rules"], episodes, judge,
                               settings.n_boot, settings.eval_seed),
                "q2": _compare(best["cost-sensitive"], best["class-balanced"], episodes,
                               judge, settings.n_boot, settings.eval_seed)})
        groups.append({"maps": maps, "max_steps": int(limit), "floors": floors,
                       "judging_episodes": int(judge.sum())})

    def wins(g: dict, q: str, who: str) -> int:
        return sum(1 for f in g["floors"] if f[q] and f[q]["winner"] == who)

    head = next((g for g in groups if g["maps"] == "held-out"
                 and g["max_steps"] == settings.max_steps), None)
    if head is None:
        head = next(g for g in groups if g["max_steps"] == settings.max_steps)
    lw, rw = wins(head, "q1", "first"), wins(head, "q1", "second")
    status = ("holds" if lw and not rw else "holds partly" if lw and rw
              else "does not hold")

    def sentence(g: dict) -> str:
        parts = []
        for f in g["floors"]:
            q = f["q1"]
            if q is None:
                parts.append(f"success >= {f['floor']:g}: no comparison (a family keeps no "
                             "condition at this floor)")
                continue
            who = WINNER_WORDS[q["winner"]]
            parts.append(f"success >= {f['floor']:g}: {q['first']} ({q['first_policy']}) "
                         f"{q['first_contacts']:.1f} contacts vs {q['second']} "
                         f"({q['second_policy']}) {q['second_contacts']:.1f}, difference "
                         f"{q['diff']:+.1f} (95 % CI {q['lo']:+.1f} to {q['hi']:+.1f}): "
                         f"{who}")
        q2 = (wins(g, "q2", "first"), wins(g, "q2", "second"))
        return (f"{g['maps']} maps, limit {g['max_steps']} steps ({g['judging_episodes']} "
                f"judging episodes): " + "; ".join(parts) + f". Cost-sensitive beats "
                f"class-balanced at {q2[0]} floors, loses at {q2[1]}")

    text = ("Closed-loop verdict (rules fixed before the run: " + " ".join(CLOSED_LOOP_RULES)
            + ") " + ". ".join(sentence(g) for g in groups) + ".")
    q3 = adapt_verdict(adapt, settings) if adapt else None
    if q3 is not None:
        text += " " + q3["text"]
    return {"status": status, "learned_wins": lw, "rule_wins": rw,
            "headline_maps": head["maps"], "groups": groups, "text": text,
            "rules": list(CLOSED_LOOP_RULES), "q3": q3}


def adapt_verdict(adapt: dict, settings: Any) -> dict[str, Any]:
    """Q3 of :data:`CLOSED_LOOP_RULES` from the rounds of on-policy retraining (their
    records and per-episode contact and success)."""
    rounds, ep = adapt["rounds"], adapt["episodes"]
    last = len(rounds) - 1
    ds = paired_difference(ep[f"{last}/success"], ep["0/success"], settings.n_boot,
                           settings.eval_seed)
    dc = paired_difference(ep[f"{last}/contact"], ep["0/contact"], settings.n_boot,
                           settings.eval_seed)
    helps = ds["lo"] > 0 and dc["hi"] <= 0
    hurts = ds["hi"] < 0 or dc["lo"] > 0
    outcome = "helps" if helps else "hurts" if hurts else "neither"
    last_round = tolerance("closed_loop", "target_round")
    ratio = tolerance("closed_loop", "target_ratio")
    met = [r["round"] for r in rounds if r["round"] <= last_round
           and r["alert_over_offline_fpr"] <= ratio]
    per = "; ".join(f"round {r['round']}: on {r['slowed_fraction']:.3f} of the time at "
                    f"offline FPR {r['offline_fpr']:.3f} ({r['alert_over_offline_fpr']:.1f}x), "
                    f"{r['episodes_in_contact']:.0f} contacts, success {r['success_rate']:.3f}, "
                    f"extra time p90 {r['extra_time_p90_s']:+.1f} s" for r in rounds)
    text = (f"Q3, on-policy retraining ({adapt['label']}, {adapt['maps']} maps): {per}. Round "
            f"{last} against round 0: success {ds['diff'] / len(ep['0/success']):+.3f} "
            f"(paired 95 % CI {ds['lo'] / len(ep['0/success']):+.3f} to "
            f"{ds['hi'] / len(ep['0/success']):+.3f}), contacts {dc['diff']:+.0f} (CI "
            f"{dc['lo']:+.0f} to {dc['hi']:+.0f}): {outcome}. Target (alert share <= "
            f"{ratio:g}x the offline FPR by round {last_round}): "
            f"{'met at round ' + str(met[0]) if met else 'not met'}. "
            "Measured beside it, by the counterfactual label of every tick: "
            + "; ".join(f"round {r['round']}: {r['in_loop_positive_share']:.3f} of the ticks "
                        "would meet a failure without a response"
                        + (f" ({r['no_monitor_positive_share']:.3f} with no monitor)"
                           if "no_monitor_positive_share" in r else "")
                        + ", the response on in "
                        f"{r['in_loop_fpr']:.3f} of the others "
                        f"({r['in_loop_fpr_over_offline_fpr']:.1f}x the offline FPR) and "
                        f"{r['in_loop_tpr']:.3f} of those" for r in rounds) + ".")
    return {"outcome": outcome, "success": ds, "contacts": dc, "target_met_round":
            met[0] if met else None, "text": text}
