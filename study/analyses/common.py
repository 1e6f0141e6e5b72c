"""What several analyses share: the two approaches of Tables 1-3, the ablation's
conditions, the trivial rows, the hand-rule rows and the HSR-lift note.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from navfail.calibration import threshold_for_fpr
from navfail.data.table import FeatureTable
from navfail.metrics.evaluation import aggregate, evaluate
from navfail.training.runs import CVRun
from navfail.training.spec import RunSpec
from study.analyses.context import Context
from study.analyses.tables import (
    row,
    summary_cells,
)

#: The paper's two approaches (Tables 1-3): "standard" is class-balanced training,
#: "cost-sensitive" the fixed consequence weighting.
STANDARD, COST_SENSITIVE = "class_balanced", "fixed"
APPROACH = {"standard": STANDARD, "cost_sensitive": COST_SENSITIVE}
CONDITIONS = ("class_balanced", "threshold_moving", "fixed", "dynamic", "adaptive")
CONDITION_NAMES = {"class_balanced": "Class-bal.", "threshold_moving": "Thresh-move",
                   "fixed": "Fixed cons.", "dynamic": "Dyn. only", "adaptive": "Dyn.+adapt.",
                   "all_positive": "trivial: all positive",
                   "all_negative": "trivial: all negative"}


def trivial_rows(t: FeatureTable, folds: list[np.ndarray], metrics: list[str],
                 labels: Callable[[str], dict]) -> list[dict]:
    """Predict-all-positive and predict-all-negative over the same test folds."""
    out = []
    for name, value in (("all_positive", 1.0), ("all_negative", 0.0)):
        per = [evaluate(np.full(len(i), value), t.target[i], t.cost[i], levels=t.levels)
               for i in folds]
        out.append(row(labels(name), summary_cells(aggregate(per), metrics)))
    return out


#: A rule trains on nothing, so the weighting is moot; its runs use the unweighted one.
RULE_SCHEME = "none"
#: The false-alarm rates at which learned models and rules are compared offline (fixed
#: before the first comparison was run).
MATCHED_FPRS = (0.05, 0.1, 0.2)


def rule_names(ctx: Context) -> list[str]:
    """The hand rules every table carries (``analyses.rules``)."""
    return list(ctx.analysis.get("rules") or [])


def rule_label(ctx: Context, name: str) -> str:
    """A rule's name with its operating point, e.g. ``rule: clearance < 0.8 m``."""
    from navfail.models.factory import estimator_factory

    r = estimator_factory(ctx.cfg["models"][name])()  # its settings, defaults resolved
    limits = {"clearance": f"clearance < {r.distance_m:g} m",
              "clearance_window": f"the window's smallest clearance < {r.distance_m:g} m",
              "ttc": f"time to collision < {r.ttc_s:g} s",
              "deviation": f"path deviation > {r.deviation_m:g} m"}
    return "rule: " + (" or ".join(limits.values()) if r.rule == "any" else limits[r.rule])


def rule_specs(ctx: Context, data: str, **kw: Any) -> list[RunSpec]:
    """Every hand rule's cross-validation on ``data`` (what :func:`rule_rows` reads)."""
    return [ctx.spec(data, name, RULE_SCHEME, **kw) for name in rule_names(ctx)]


def rule_rows(ctx: Context, data: str, metrics: list[str], labels: Callable[[str], dict]
              ) -> tuple[list[dict], dict[str, dict]]:
    """Each hand rule at its configured limit over the same folds: rows and facts."""
    rows, facts = [], {}
    t = ctx.table(data)
    for name in rule_names(ctx):
        s = ctx.run(data, name, RULE_SCHEME).summary(t)
        rows.append(row(labels(name), summary_cells(s, metrics)))
        facts[name] = {k: s[k]["mean"] for k in s}
    return rows, facts


def at_fpr_on_test(run: CVRun, t: FeatureTable, fpr: float) -> list[dict[str, float]]:
    """Per fold: the metrics at the threshold that reaches ``fpr`` on the test fold itself
    (reading the fold's ROC curve: a comparison of rankings at one false-alarm rate, not
    a deployable operating point, which calibration episodes choose)."""
    out = []
    for f in run.folds:
        ti = f["test_idx"]
        thr = threshold_for_fpr(f["proba"], t.target[ti], fpr)
        out.append(evaluate(f["proba"], t.target[ti], t.cost[ti], thr, t.levels))
    return out


def fold_test_indices(run: CVRun) -> list[np.ndarray]:
    return [f["test_idx"] for f in run.folds]


def lift_note() -> str:
    return ("`hsr_lift` = HSR - FPR: what a method detects beyond a rule that alerts at "
            "random on the same share of windows (which reaches HSR = FPR, the line between "
            "the two trivial rows). A lift near 0 is no better than trivial.")
