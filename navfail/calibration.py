"""Decision thresholds chosen on calibration data (paper section 4.4).

Thresholds are selected on held-out *calibration* episodes and then frozen
before the test fold is scored, so no test label touches the operating point.

>>> import numpy as np
>>> p = np.array([0.1, 0.2, 0.3, 0.4, 0.9, 0.8])
>>> y = np.array([0, 0, 0, 0, 1, 1])
>>> t = threshold_for_fpr(p, y, 0.25)
>>> float(((p >= t) & (y == 0)).sum() / (y == 0).sum())
0.25
"""

from __future__ import annotations

import numpy as np

from navfail import metrics as M


def _check(proba: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    p = np.asarray(proba, dtype=np.float64).reshape(-1)
    y = np.asarray(target).astype(np.int64).reshape(-1)
    if p.shape != y.shape:
        raise ValueError(f"target: shape {y.shape} differs from proba {p.shape}")
    if len(p) == 0:
        raise ValueError("proba: no calibration samples")
    return p, y


def threshold_for_fpr(proba: np.ndarray, target: np.ndarray, target_fpr: float) -> float:
    """The lowest threshold whose false-positive rate on these samples is <= ``target_fpr``.

    Alerts are ``proba >= threshold``. With ties the rate can fall below the target;
    it never exceeds it.
    """
    if not 0.0 <= float(target_fpr) <= 1.0:
        raise ValueError(f"target_fpr: must be in [0, 1], got {target_fpr!r}")
    p, y = _check(proba, target)
    neg = np.sort(p[y == 0])[::-1]
    if len(neg) == 0:
        raise ValueError("target: calibration samples hold no negative, FPR undefined")
    k = int(np.floor(target_fpr * len(neg) + 1e-9))  # negatives allowed above threshold
    if k >= len(neg):
        return float(min(neg[-1], p.min()))
    # every negative scoring >= threshold is an alarm: sit just above the (k+1)-th
    return float(np.nextafter(neg[k], np.inf))


def threshold_max_cw_f1(proba: np.ndarray, target: np.ndarray, cost: np.ndarray,
                        n_grid: int = 199) -> float:
    """Threshold moving: the threshold in (0, 1) that maximises cost-weighted F1 here."""
    p, y = _check(proba, target)
    grid = np.linspace(0.005, 0.995, n_grid)
    scores = [float(M.cost_weighted_f1(p, y, cost, threshold=float(t))) for t in grid]
    return float(grid[int(np.nanargmax(scores))])
