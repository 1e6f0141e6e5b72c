"""Beyond the paper: the sceptic's baseline. Plain log-loss training with a cost-tuned
threshold, against weighting the loss, per model, at equal false-positive rates.

Weighting the loss is not the only way to make a classifier cost-sensitive:
scikit-learn's maintainers recommend training on the plain log-loss and tuning the
decision threshold for the cost instead (``TunedThresholdClassifierCV`` with a cost
scorer). Here that is done on calibration episodes. Fold by fold, the calibration set
is every other fold's test episodes, scored by models that never trained on them: the
thresholds of fold k read no label of fold k directly, though the models that scored
the calibration episodes trained on fold k among others, and a threshold tuned on their
scores is applied to fold k's own model (so "the same FPR" holds exactly on the
calibration episodes and approximately on the test fold, which the table shows):

- *log-loss + tuned threshold*: unweighted training (``weighting=none``), the threshold
  minimising the missed label cost plus ``fp_cost`` per false alarm on the calibration
  episodes (:func:`navfail.calibration.threshold_min_cost`);
- *weighted loss at the same FPR*: the weighted model (``weighting``), its threshold
  reaching the baseline's calibration false-positive rate on the same episodes;
- *weighted loss, tuned*: the weighted model with its own cost-tuned threshold;
- *the hand rule at the same FPR* (``rule``), as every learned claim carries it.

All are scored on the same test episodes; the differences have a paired episode
bootstrap (:func:`navfail.metrics.functional.paired_episode_bootstrap`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from navfail.calibration import threshold_for_fpr, threshold_min_cost
from navfail.data.table import FeatureTable
from navfail.metrics.functional import episode_sums, paired_episode_bootstrap
from navfail.training.runs import CVRun
from navfail.training.spec import RunSpec
from study.analyses.common import RULE_SCHEME, rule_label
from study.analyses.context import Context
from study.analyses.frontier import fpr_at
from study.analyses.tables import cell, row, table

#: The unweighted training of the baseline.
LOG_LOSS = "none"
#: The operating points of each model's comparison, in table order.
SIDES = ("log_loss_tuned", "weighted_at_fpr", "weighted_tuned", "weighted_at_0.5",
         "rule_at_fpr")
METRICS = ["hsr", "fpr", "cost_per_episode", "threshold_mean", "d_hsr", "d_hsr_lo",
           "d_hsr_hi", "d_cost_per_episode", "d_cost_lo", "d_cost_hi"]


def compare(t: FeatureTable, base: CVRun, weighted: CVRun, rule: CVRun, *, fp_cost: float,
            n_boot: int, seed: int) -> dict[str, Any]:
    """The comparison of the module docstring for one model: per side, pooled HSR, FPR,
    cost per test episode and mean threshold; and each side's paired difference from the
    baseline (HSR and cost per episode, with 95 % intervals)."""
    runs = {"base": base, "weighted": weighted, "rule": rule}
    folds = [r.folds for r in runs.values()]
    for fs in zip(*folds, strict=True):
        if any(not np.array_equal(fs[0]["test_idx"], f["test_idx"]) for f in fs[1:]):
            raise ValueError("the baseline, weighted and rule runs: different test folds")
    y_all, c_all = t.target.astype(np.int64), t.cost.astype(np.float64)
    hard: dict[str, list[np.ndarray]] = {s: [] for s in SIDES}
    # each fold's thresholds, per side
    thresholds: dict[str, list[float]] = {s: [] for s in SIDES}
    idx = []
    for k in range(len(base.folds)):
        ti = base.folds[k]["test_idx"]
        ci = np.concatenate([f["test_idx"] for j, f in enumerate(base.folds) if j != k])
        cal = {n: np.concatenate([f["proba"] for j, f in enumerate(r.folds) if j != k])
               for n, r in runs.items()}
        test = {n: r.folds[k]["proba"] for n, r in runs.items()}
        yc, cc = y_all[ci], c_all[ci]
        thr = {"log_loss_tuned": threshold_min_cost(cal["base"], yc, cc, fp_cost)}
        target = fpr_at(cal["base"], yc, thr["log_loss_tuned"])
        thr["weighted_at_fpr"] = threshold_for_fpr(cal["weighted"], yc, target)
        thr["weighted_tuned"] = threshold_min_cost(cal["weighted"], yc, cc, fp_cost)
        thr["weighted_at_0.5"] = 0.5
        thr["rule_at_fpr"] = threshold_for_fpr(cal["rule"], yc, target)
        source = {"log_loss_tuned": "base", "rule_at_fpr": "rule"}
        for s in SIDES:
            hard[s].append(test[source.get(s, "weighted")] >= thr[s])
            thresholds[s].append(thr[s])
        idx.append(ti)
    ti = np.concatenate(idx)
    y, c, g = y_all[ti], c_all[ti], t.group[ti]
    min_cost = float(t.levels.high_severity)
    sums = {s: episode_sums(np.concatenate(v), y, c, g, min_cost=min_cost)
            for s, v in hard.items()}
    n_ep = len(sums["log_loss_tuned"]["high"])
    out: dict[str, Any] = {"fp_cost": fp_cost, "episodes": n_ep, "sides": {}}
    # the cost the thresholds were tuned for, as totals the bootstrap can resample
    totals = {s: {**v, "missed_cost": v["missed_cost"] + fp_cost * v["fp"]}
              for s, v in sums.items()}
    zero = {"diff": 0.0, "lo": 0.0, "hi": 0.0}
    for s, v in sums.items():
        total = totals[s]
        d = ({"hsr": zero, "missed_cost": zero} if s == "log_loss_tuned" else
             paired_episode_bootstrap(totals["log_loss_tuned"], total, n_boot=n_boot,
                                      seed=seed))
        out["sides"][s] = {
            "hsr": float(v["detected"].sum() / v["high"].sum()),
            "fpr": float(v["fp"].sum() / v["negatives"].sum()),
            "cost_per_episode": float(total["missed_cost"].sum() / n_ep),
            "threshold_mean": float(np.mean(thresholds[s])),
            "thresholds": [float(x) for x in thresholds[s]],
            "d_hsr": d["hsr"],
            "d_cost_per_episode": {k: x / n_ep for k, x in d["missed_cost"].items()}}
    return out


def tuned_threshold_runs(ctx: Context) -> list[RunSpec]:
    """What :func:`tuned_threshold` reads: every model under log loss and under the
    weighting, and the rule."""
    a = ctx.analysis["tuned_threshold"]
    return [*(ctx.spec("sim", m, s) for m in ctx.analysis["models"]["models"]
              for s in (LOG_LOSS, str(a["weighting"]))),
            ctx.spec("sim", str(a["rule"]), RULE_SCHEME)]


def tuned_threshold(ctx: Context) -> dict[str, Any]:
    """Every model: log-loss training with a cost-tuned threshold against the weighted
    loss at the same false-positive rate, beside the hand rule there."""
    a = ctx.analysis["tuned_threshold"]
    t = ctx.table("sim")
    models = list(ctx.analysis["models"]["models"])
    runs = {m: (ctx.run("sim", m, LOG_LOSS), ctx.run("sim", m, str(a["weighting"])))
            for m in models}
    rule = ctx.run("sim", str(a["rule"]), RULE_SCHEME)
    n_boot, fp_cost = int(ctx.analysis["paired"]["n_boot"]), float(a["fp_cost"])
    facts, rows = {}, []
    for m, (base, w) in runs.items():
        f = facts[m] = compare(t, base, w, rule, fp_cost=fp_cost, n_boot=n_boot,
                               seed=ctx.seed)
        for s in SIDES:
            v = f["sides"][s]
            dh, dc = v["d_hsr"], v["d_cost_per_episode"]
            rows.append(row({"model": m, "operating_point": s}, {
                "hsr": cell(v["hsr"]), "fpr": cell(v["fpr"]),
                "cost_per_episode": cell(v["cost_per_episode"]),
                "threshold_mean": cell(v["threshold_mean"]),
                "d_hsr": cell(dh["diff"]), "d_hsr_lo": cell(dh["lo"]),
                "d_hsr_hi": cell(dh["hi"]),
                "d_cost_per_episode": cell(dc["diff"]), "d_cost_lo": cell(dc["lo"]),
                "d_cost_hi": cell(dc["hi"])}))
    note = (f"Per model and fold, the calibration episodes are the other folds' test "
            f"episodes (scored by models that never trained on them; those models trained "
            f"on the judged fold among others, so its labels reach its thresholds "
            f"indirectly). log_loss_tuned: "
            f"unweighted training, threshold minimising the missed label cost plus "
            f"{fp_cost:g} per false alarm on the calibration episodes; weighted_at_fpr: "
            f"the {a['weighting']} weighting with the threshold reaching the baseline's "
            f"calibration FPR; weighted_tuned: the same model with its own cost-tuned "
            f"threshold; weighted_at_0.5: at the paper's threshold; rule_at_fpr: "
            f"{rule_label(ctx, str(a['rule']))} at the baseline's calibration FPR. "
            f"cost_per_episode: missed label cost + {fp_cost:g} x false alarms per test "
            f"episode. d_*: the side minus log_loss_tuned, with paired 95 % bootstrap "
            f"intervals over test episodes.")
    return {"tables": {"tuned_threshold": table(
        "The sceptic's baseline: log-loss training with a cost-tuned threshold, against "
        "the weighted loss at the same false-positive rate", ["model", "operating_point"],
        METRICS, rows, note, data=t)},
        "facts": {"weighting": str(a["weighting"]), "fp_cost": fp_cost,
                  "rule": str(a["rule"]), "models": facts}}
