"""The hazard families' verdict, judged at report time from the stored episode records.

The rule and its numbers are the ``closed_loop_families`` entry of ``study/claims.yaml``
(committed before the first evaluation episode; the report prints that commit). Per
family, the primary pair is the best learned arm against the best hand rule, each chosen
on calibration episodes only (:mod:`study.closed_loop.families`). A learned arm's
outcome in an episode is the majority over its training seeds (2 of 3), so that every
test is on paired binary outcomes; its rates are also given as seed means.

>>> round(mcnemar_p(12, 3), 4)
0.0352
>>> holm([0.01, 0.04, 0.03, 0.005])
[0.03, 0.06, 0.06, 0.02]
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy import stats

from study.claims import entry, tolerance

NAME = "closed_loop_families"
#: The outcome words, by template; no other words judge a family.
OUTCOMES = ("learned wins", "rule wins", "equivalent", "inconclusive", "no headroom")


def mcnemar_p(b: int, c: int) -> float:
    """Exact two-sided McNemar p-value of ``b`` and ``c`` discordant pairs."""
    n = b + c
    return 1.0 if n == 0 else float(min(1.0, 2.0 * stats.binom.cdf(min(b, c), n, 0.5)))


def holm(p: list[float]) -> list[float]:
    """Holm-adjusted p-values (step-down, monotone, capped at 1)."""
    order = np.argsort(p)
    out = np.empty(len(p))
    run = 0.0
    for rank, i in enumerate(order):
        run = max(run, min(1.0, (len(p) - rank) * p[i]))
        out[i] = run
    return [round(float(x), 12) for x in out]


def paired_interval(a: np.ndarray, b: np.ndarray, level: float = 0.95) -> list[float]:
    """The mean paired difference ``a - b`` and its Wald interval: [diff, lo, hi]."""
    d = np.asarray(a, np.float64) - np.asarray(b, np.float64)
    z = stats.norm.ppf(0.5 + level / 2)
    se = float(d.std(ddof=1) / math.sqrt(len(d))) if len(d) > 1 else 0.0
    m = float(d.mean())
    return [m, m - z * se, m + z * se]


def bootstrap_interval(a: np.ndarray, b: np.ndarray, n_boot: int, seed: int) -> list[float]:
    """The mean paired difference ``a - b`` and its paired bootstrap 95 % interval."""
    d = np.asarray(a, np.float64) - np.asarray(b, np.float64)
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0, 13)))
    means = d[rng.integers(0, len(d), size=(n_boot, len(d)))].mean(axis=1)
    return [float(d.mean()), float(np.percentile(means, 2.5)),
            float(np.percentile(means, 97.5))]


def mcnemar_power(n: int, discordance: float, delta: float, alpha: float) -> float:
    """Power of the two-sided McNemar test on ``n`` pairs for a difference ``delta`` in
    success at level ``alpha``, given the share of discordant pairs (Connor's normal
    approximation)."""
    if discordance <= delta * delta or discordance <= 0:
        return float("nan")
    z = stats.norm.ppf(1 - alpha / 2)
    num = delta * math.sqrt(n) - z * math.sqrt(discordance)
    return float(stats.norm.cdf(num / math.sqrt(discordance - delta * delta)))


def _seed_keys(ep: dict[str, np.ndarray], family: str, rid: int, key: str) -> list[str]:
    """The keys of one arm's per-seed records of ``key`` (its mean's alone for one seed)."""
    seeds = sorted(k for k in ep if k.startswith(f"{family}__{rid}__seed")
                   and k.endswith(f"__{key}"))
    return seeds or [f"{family}__{rid}__{key}"]


def _arm_episodes(ep: dict[str, np.ndarray], family: str, rid: int, key: str
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(binary by majority over seeds, seed mean) of one arm's per-episode ``key``."""
    mean = np.asarray(ep[f"{family}__{rid}__{key}"], np.float64)
    seeds = _seed_keys(ep, family, rid, key)
    if len(seeds) == 1:
        return mean, mean
    stack = np.stack([ep[k] for k in seeds])
    return (stack.mean(axis=0) > 0.5).astype(np.float64), mean


def judge(stored: dict[str, Any], episodes: dict[str, np.ndarray]) -> dict[str, Any]:
    """Each family's outcome and the headline, by the registered rule."""
    t = {k: tolerance(NAME, k) for k in ("contact_margin_pp", "equivalence_pp",
                                         "headroom_pp", "alpha", "power_delta_pp",
                                         "fpr_ratio")}
    s = stored["settings"]
    limit, dt = float(s["max_steps"]), float(stored["dt"])
    n_judged = max(len([x for x in stored["families"] if x.startswith("F")]), 1)
    rows = []
    for f, res in stored["families"].items():
        g, pr = res["gate"], res["primary"]
        li, ri = pr["learned_id"], pr["rule_id"]
        lc, lc_mean = _arm_episodes(episodes, f, li, "contact")
        ls, ls_mean = _arm_episodes(episodes, f, li, "success")
        rc = episodes[f"{f}__{ri}__contact"]
        rs = episodes[f"{f}__{ri}__success"]
        # mission time (s): a success's own, every other episode at the limit; a learned
        # arm's averaged over its seeds
        lt = dt * np.mean([np.where(episodes[k] > 0,
                                    episodes[k.replace("__success", "__steps")] - 1, limit)
                           for k in _seed_keys(episodes, f, li, "success")], axis=0)
        rt = dt * np.where(rs > 0, episodes[f"{f}__{ri}__steps"] - 1, limit)
        b = int(((ls == 1) & (rs == 0)).sum())
        c = int(((ls == 0) & (rs == 1)).sum())
        model = next(r for r in res["records"] if r["id"] == li).get("model")
        hsr = [o.get("hsr") for o in stored["offline"].get(model, [])]
        rows.append({
            "family": f, "judged": f.startswith("F"), "learned": pr["learned"],
            "rule": pr["rule"], "learned_eligible": pr["learned_eligible"],
            "episodes": len(rs),
            "learned_success": float(ls.mean()), "learned_success_seed_mean":
                float(ls_mean.mean()), "rule_success": float(rs.mean()),
            "learned_contact": float(lc.mean()), "learned_contact_seed_mean":
                float(lc_mean.mean()), "rule_contact": float(rc.mean()),
            "success_diff": paired_interval(ls, rs), "contact_diff": paired_interval(lc, rc),
            "time_diff_s": bootstrap_interval(lt, rt, 2000, 0),
            "discordant": [b, c], "p": mcnemar_p(b, c),
            "gate_gain": float(g["gain"]), "headroom": g["gain"] * 100 >= t["headroom_pp"],
            "power": mcnemar_power(len(rs), float(g["discordance"]),
                                   t["power_delta_pp"] / 100, t["alpha"] / n_judged),
            "offline_hsr": float(np.mean(hsr)) if hsr and None not in hsr else None,
            "in_loop_fpr": pr["in_loop_fpr"], "shadow_fpr": pr["shadow_fpr"],
            "fpr_ratio": pr["in_loop_fpr"] / pr["shadow_fpr"] if pr["shadow_fpr"] > 0
            else float("nan")})
    tested = [r for r in rows if r["judged"] and r["headroom"]]
    for r, p in zip(tested, holm([r["p"] for r in tested]), strict=True):
        r["p_holm"] = p
    for r in rows:
        r.setdefault("p_holm", r["p"] if not r["judged"] else None)
        r["outcome"] = outcome(r, t)
        r["fpr_target_met"] = bool(r["fpr_ratio"] <= t["fpr_ratio"]) \
            if math.isfinite(r["fpr_ratio"]) else None
    wins = [r["family"] for r in rows if r["judged"] and r["outcome"] == "learned wins"]
    leak = any(r["family"] == "C2" and r["outcome"] == "learned wins" for r in rows)
    judged = [r for r in rows if r["judged"]]
    null = bool(judged) and all(r["outcome"] == "equivalent" for r in judged)
    status = "holds" if wins and not leak else "does not hold"
    text = ("; ".join(f"{r['family']}: {r['outcome']}" for r in rows)
            + (f". A learned monitor wins in {', '.join(wins)}" if wins else
               ". A learned monitor wins in none of F1-F4")
            + (" and also in C2, which flags a leak" if leak else "")
            + (" (a powered null in every family)" if null else "") + ".")
    return {"rows": rows, "status": status, "text": text, "wins": wins, "leak": leak,
            "powered_null": null, "tolerances": t, "rule": entry(NAME)["rule"]}


def outcome(r: dict[str, Any], t: dict[str, float]) -> str:
    """One family's outcome word (:data:`OUTCOMES`), by the rule's gatekeeping."""
    if r["judged"] and not r["headroom"]:
        return "no headroom"
    alpha = t["alpha"]
    p = r["p_holm"] if r["p_holm"] is not None else r["p"]
    b, c = r["discordant"]
    non_inferior = r["contact_diff"][2] <= t["contact_margin_pp"] / 100
    if non_inferior and p < alpha and b > c:
        return "learned wins"
    if (p < alpha and c > b) or r["contact_diff"][1] > 0:
        return "rule wins"
    eq = t["equivalence_pp"] / 100
    if non_inferior and -eq <= r["success_diff"][1] and r["success_diff"][2] <= eq:
        return "equivalent"
    return "inconclusive"


def verdict_lines(v: dict[str, Any]) -> list[str]:
    """The verdict as console lines: one per family, then the headline."""
    out = []
    for r in v["rows"]:
        sd, cd = r["success_diff"], r["contact_diff"]
        out.append(f"{r['family']}: {r['outcome']} - {r['learned']} success "
                   f"{r['learned_success']:.3f} against {r['rule']} {r['rule_success']:.3f} "
                   f"(difference {100 * sd[0]:+.1f} pp [{100 * sd[1]:+.1f}, "
                   f"{100 * sd[2]:+.1f}]; contacts {100 * cd[0]:+.1f} pp "
                   f"[{100 * cd[1]:+.1f}, {100 * cd[2]:+.1f}]; McNemar "
                   f"{r['discordant'][0]}:{r['discordant'][1]}, p "
                   f"{r['p_holm'] if r['p_holm'] is not None else r['p']:.3g})")
    out.append(f"Verdict: **{v['status']}**. {v['text']}")
    return out
