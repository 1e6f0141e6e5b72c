"""Standard and safety metrics of one set of predictions, as a flat dict."""

from __future__ import annotations

import numpy as np
import torch
from sklearn.metrics import roc_auc_score

from navfail import metrics as M
from navfail.checks import ConfigError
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
    p = np.asarray(proba, dtype=np.float64).reshape(-1)
    y = np.asarray(target).astype(np.int64).reshape(-1)
    c = np.asarray(cost, dtype=np.float64).reshape(-1)
    if not len(p) == len(y) == len(c):
        raise ConfigError(f"proba, target, cost: lengths differ ({len(p)}, {len(y)}, {len(c)})")
    lv = levels or CostLevels()
    high, collision = lv.high_severity, lv.collision
    positive = y == 1
    if not (positive | (y == 0)).all():
        raise ConfigError("target: must be 0 or 1")
    alert = p >= threshold
    tp = int(np.count_nonzero(alert & positive))
    n_pos, n_alert = int(np.count_nonzero(positive)), int(np.count_nonzero(alert))
    both = 0 < n_pos < len(y)
    out = {
        # scikit-learn's accuracy, precision, recall and F1 (zero_division=NaN), the same
        # bytes from the confusion counts (tests/metrics), without its input checks: they
        # cost more than the metrics on every fold and threshold of a reproduction
        "accuracy": float(np.count_nonzero(alert == positive) / len(y)) if len(y)
        else float("nan"),
        "precision": _ratio(tp, n_alert),
        "recall": _ratio(tp, n_pos),
        "f1": _ratio(2.0 * tp, float(n_pos) + float(n_alert)),
        "auroc": float(roc_auc_score(y, p)) if both else float("nan"),
    }
    # the safety metrics check their inputs once, then read the same tensors unchecked
    pt, yt, ct = (torch.from_numpy(np.ascontiguousarray(a)) for a in (p, y, c))
    out["hsr"] = float(M.high_severity_recall(pt, yt, ct, threshold=threshold, min_cost=high))
    fast = {"threshold": threshold, "validate_args": False}
    out["cdr"] = float(M.cost_detection_rate(pt, yt, ct, **fast))
    out["cw_f1"] = float(M.cost_weighted_f1(pt, yt, ct, **fast))
    out["fpr"] = float(M.false_positive_rate(pt, yt, ct, **fast))
    out["missed_cost"] = float(M.missed_cost(pt, yt, ct, **fast))
    # always present, so folds aggregate alike: NaN recall where a fold has no collision
    out["collision_recall"] = float(M.collision_recall(pt, yt, ct, min_cost=collision,
                                                       **fast))
    out["missed_collision_cost"] = float(M.missed_cost(pt, yt, ct, min_cost=collision,
                                                       **fast))
    return out


def _ratio(num: float, den: float) -> float:
    return float(num / den) if den else float("nan")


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
