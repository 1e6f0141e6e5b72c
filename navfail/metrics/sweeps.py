"""Safety metrics as the decision threshold moves.

:func:`threshold_sweep` checks its inputs once and then evaluates HSR, CDR, CW-F1, FPR
and missed cost at every threshold with ``validate_args=False``, so a 200-point
sweep costs 200 sums rather than 200 validations. The TensorBoard records, the
report's frontier curves and threshold moving (:mod:`navfail.calibration`) all
read it.

>>> import numpy as np
>>> s = threshold_sweep(np.array([0.9, 0.2, 0.6]), np.array([1, 1, 0]),
...                     np.array([5.0, 25.0, 0.0]), thresholds=[0.1, 0.5, 0.95])
>>> s["hsr"].tolist(), s["fpr"].tolist(), s["missed_cost"].tolist()
([1.0, 0.5, 0.0], [1.0, 1.0, 0.0], [0.0, 25.0, 30.0])
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from navfail.metrics import functional
from navfail.metrics.functional import ArrayLike

#: What :func:`threshold_sweep` returns beside the thresholds, each an array over them.
SWEPT = ("hsr", "cdr", "cw_f1", "fpr", "missed_cost")


def threshold_sweep(proba: ArrayLike, target: ArrayLike, cost: ArrayLike,
                    n: int = 101, thresholds: Sequence[float] | np.ndarray | None = None,
                    min_cost: float = functional.HIGH_SEVERITY_COST) -> dict[str, np.ndarray]:
    """:data:`SWEPT` at ``thresholds`` (default ``n`` evenly spaced over [0, 1]); HSR
    counts the samples of cost ``>= min_cost``."""
    ts = np.linspace(0.0, 1.0, n) if thresholds is None else np.asarray(thresholds, float)
    for t in ts:
        functional.check_threshold(float(t))
    functional._inputs(proba, target, cost, float(ts[0]) if len(ts) else 0.5)  # checked once
    kw = {"validate_args": False}
    fns = {"hsr": functional.high_severity_recall, "cdr": functional.cost_detection_rate,
           "cw_f1": functional.cost_weighted_f1, "fpr": functional.false_positive_rate,
           "missed_cost": functional.missed_cost}
    out = {name: np.array([float(fn(proba, target, cost, threshold=float(t),
                                    **(kw | {"min_cost": min_cost} if name == "hsr" else kw)))
                           for t in ts]) for name, fn in fns.items()}
    return {"threshold": ts, **out}
