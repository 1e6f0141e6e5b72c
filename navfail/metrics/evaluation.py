"""Standard and safety metrics of one set of predictions, as a flat dict."""

from __future__ import annotations

import numpy as np
from sklearn.metrics import accuracy_score, f1_score, precision_score, recall_score, roc_auc_score

from navfail import metrics as M
from navfail.labels import CostLevels

STANDARD = ("accuracy", "precision", "recall", "f1", "auroc")
SAFETY = ("hsr", "cdr", "cw_f1", "fpr", "missed_cost")
COLLISION = ("collision_recall", "missed_collision_cost")


def evaluate(proba: np.ndarray, target: np.ndarray, cost: np.ndarray,
             threshold: float = 0.5, levels: CostLevels | None = None) -> dict[str, float]:
    """Accuracy, precision, recall, F1, AUROC, HSR, CDR, CW-F1, FPR, missed cost,
    collision recall (NaN without collisions) and missed collision cost.

    High severity (HSR) is a cost of at least ``levels.high_severity`` and a collision
    one of ``levels.collision``: the levels the costs were made with (default the
    paper's 1:5:25).

    >>> r = evaluate(np.array([0.9, 0.2, 0.7, 0.1]), np.array([1, 1, 1, 0]),
    ...              np.array([25.0, 5.0, 1.0, 0.0]))
    >>> r["hsr"], r["missed_cost"], r["collision_recall"]
    (0.5, 5.0, 1.0)
    """
    p = np.asarray(proba, dtype=np.float64)
    y = np.asarray(target).astype(np.int64)
    c = np.asarray(cost, dtype=np.float64)
    lv = levels or CostLevels()
    high, collision = lv.high_severity, lv.collision
    hard = (p >= threshold).astype(np.int64)
    both = len(np.unique(y)) == 2
    out = {
        "accuracy": float(accuracy_score(y, hard)),
        "precision": float(precision_score(y, hard, zero_division=np.nan)),
        "recall": float(recall_score(y, hard, zero_division=np.nan)),
        "f1": float(f1_score(y, hard, zero_division=np.nan)),
        "auroc": float(roc_auc_score(y, p)) if both else float("nan"),
        "hsr": float(M.high_severity_recall(p, y, c, threshold=threshold, min_cost=high)),
        "cdr": float(M.cost_detection_rate(p, y, c, threshold=threshold)),
        "cw_f1": float(M.cost_weighted_f1(p, y, c, threshold=threshold)),
        "fpr": float(M.false_positive_rate(p, y, c, threshold=threshold)),
        "missed_cost": float(M.missed_cost(p, y, c, threshold=threshold)),
    }
    # always present, so folds aggregate alike: NaN recall where a fold has no collision
    out["collision_recall"] = float(M.collision_recall(p, y, c, threshold=threshold,
                                                       min_cost=collision))
    out["missed_collision_cost"] = float(M.missed_cost(p, y, c, threshold=threshold,
                                                       min_cost=collision))
    return out


def aggregate(per_fold: list[dict[str, float]]) -> dict[str, dict[str, float]]:
    """Mean and std (population) over folds for every metric, skipping NaN folds."""
    keys = [k for k in per_fold[0] if all(k in f for f in per_fold)]
    out = {}
    for k in keys:
        v = np.array([f[k] for f in per_fold], dtype=np.float64)
        ok = ~np.isnan(v)
        out[k] = {"mean": float(v[ok].mean()) if ok.any() else float("nan"),
                  "std": float(v[ok].std()) if ok.any() else float("nan"),
                  "folds_defined": int(ok.sum())}
    return out
