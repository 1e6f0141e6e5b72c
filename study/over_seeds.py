"""The reproduction over several obstacle-map (layout) seeds: ``layout_seeds=[0,1,2]``.

Every analysis that depends on the simulated maps runs once per layout seed (the data
configs' ``layout_seed`` set to it, everything else unchanged); its tables are merged
cell by cell into the mean over seeds ± the sample standard deviation across seeds
(ddof = 1), and every claim is judged on each seed by its own rule, then combined by
:data:`SEEDS_RULE`. Analyses that do not depend on the layout seed run once, on the
first seed (:data:`SEED_FREE`).

>>> merge_cells([{"ours": 0.90, "std": 0.01, "paper": 0.95},
...              {"ours": 0.92, "std": 0.02, "paper": 0.95}])
{'ours': 0.91, 'std': 0.014142135623730963, 'paper': 0.95}
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np

from study.claims import rule_text

#: Analyses computed once, on the first seed: the real UCI data, the closed loop (its own
#: training seeds and held-out maps), the simulator scenarios (already over layout
#: seeds), the latency timings, the figures and the user's own logs.
SEED_FREE = ("uci", "closed_loop", "scenarios", "latency", "figures", "logs")

#: How a claim is judged over seeds, fixed before the first run over seeds
#: (``claims.yaml``).
SEEDS_RULE = rule_text("seeds")

#: The status of a claim whose seeds disagree.
VARIES = "varies by seed"


def with_layout_seed(c: dict[str, Any], seed: int) -> dict[str, Any]:
    """A copy of the reproduction config with every simulated data config's
    ``layout_seed`` set to ``seed``."""
    out = copy.deepcopy(c)
    for name, d in out["data"].items():
        if isinstance(d, dict) and d.get("kind", "sim") == "sim" and name != "logs":
            d["layout_seed"] = int(seed)
    return out


def merge_cells(cells: list[dict[str, float | None]]) -> dict[str, float | None]:
    """One cell from the same cell of every seed: the mean of ``ours`` and its sample
    standard deviation across seeds (None where a seed has no value; NaN, undefined,
    where a seed's value is).

    >>> merge_cells([{"ours": float("nan"), "paper": None}, {"ours": 1.0, "paper": None}])
    {'ours': nan, 'std': nan, 'paper': None}
    """
    vals = [c.get("ours") for c in cells]
    if any(v is None for v in vals):
        return {"ours": None, "std": None, "paper": cells[0].get("paper")}
    v = np.asarray(vals, dtype=np.float64)
    if not np.isfinite(v).all():
        return {"ours": float("nan"), "std": float("nan"), "paper": cells[0].get("paper")}
    return {"ours": float(v.mean()), "std": float(v.std(ddof=1)) if len(v) > 1 else None,
            "paper": cells[0].get("paper")}


def _labels(r: dict) -> tuple:
    return tuple(sorted(r["labels"].items()))


def merge_table(tables: list[dict[str, Any]], seeds: list[int]) -> dict[str, Any]:
    """The first seed's table with every cell merged over seeds; a row missing from any
    seed is left out, and the note says so."""
    first = tables[0]
    by_seed = [{_labels(r): r for r in t["rows"]} for t in tables]
    rows, missing = [], 0
    for r in first["rows"]:
        key = _labels(r)
        if not all(key in b for b in by_seed):
            missing += 1
            continue
        cells = {m: merge_cells([b[key]["cells"][m] for b in by_seed])
                 for m in r["cells"] if all(m in b[key]["cells"] for b in by_seed)}
        rows.append({"labels": r["labels"], "cells": cells})
    note = (f"{first.get('note', '')} Over layout seeds {', '.join(map(str, seeds))}: each "
            "cell is the mean of the seeds' values ± their sample standard deviation "
            "(ddof = 1); each seed's own table is in tables/seed_<s>/.").strip()
    if missing:
        note += f" {missing} rows present on only some seeds are left out."
    return {**first, "rows": rows, "note": note}


def merge_results(per_seed: dict[int, dict[str, dict]]) -> dict[str, dict]:
    """The report's results from each seed's: tables merged for the analyses every seed
    computed, the first seed's for the rest; facts per seed."""
    seeds = list(per_seed)
    first = per_seed[seeds[0]]
    out: dict[str, dict] = {}
    for name, res in first.items():
        if not all(name in per_seed[s] for s in seeds[1:]) or name in SEED_FREE:
            out[name] = res
            continue
        runs = [per_seed[s][name] for s in seeds]
        tables = {t: merge_table([r["tables"][t] for r in runs], seeds)
                  for t in res.get("tables", {})
                  if all(t in r.get("tables", {}) for r in runs)}
        out[name] = {**res, "tables": tables,
                     "facts": {"per_seed": {str(s): r.get("facts") for s, r in
                                            zip(seeds, runs, strict=True)}},
                     "seconds": sum(r.get("seconds", 0.0) for r in runs),
                     "cv_seconds": sum(r.get("cv_seconds", 0.0) for r in runs),
                     "peak_rss_mb": max(r.get("peak_rss_mb", 0.0) for r in runs),
                     "reused": all(r.get("reused") for r in runs)}
    return out


def combine_verdicts(per_seed: dict[int, list[dict[str, str]]]) -> list[dict[str, str]]:
    """Each claim's verdict over seeds by :data:`SEEDS_RULE` (claims in the first seed's
    order; a claim some seed could not judge counts as *not tested* there).

    >>> a = {"claim": "c", "status": "holds", "evidence": "e0"}
    >>> combine_verdicts({0: [a], 1: [a | {"status": "does not hold"}]})[0]["status"]
    'varies by seed'
    >>> combine_verdicts({0: [a], 1: [a | {"evidence": "e1"}]})[0]["evidence"]
    'seed 0: holds; seed 1: holds. Seed 0: e0'
    """
    seeds = list(per_seed)
    by_claim = [{v["claim"]: v for v in per_seed[s]} for s in seeds]
    out = []
    for v in per_seed[seeds[0]]:
        statuses = [b.get(v["claim"], {}).get("status", "not tested") for b in by_claim]
        status = statuses[0] if len(set(statuses)) == 1 else VARIES
        listed = "; ".join(f"seed {s}: {st}" for s, st in zip(seeds, statuses, strict=True))
        out.append({**v, "status": status,
                    "evidence": f"{listed}. Seed {seeds[0]}: {v['evidence']}"})
    return out
