"""Severity labels per timestep (paper section 3.1): worst level wins.

Levels: 0 normal, 1 path deviation (> 3 m from the start-goal line), 2 near-miss
(< 0.8 m from an obstacle surface), 3 collision (< 0.2 m). Costs follow the
configured ratio (paper 1:5:25).

>>> import numpy as np
>>> severity(np.array([5.0, 0.79, 0.19, 5.0]), np.array([0.0, 0.0, 0.0, 3.1]))
array([0, 2, 3, 1], dtype=int8)
>>> cost_of(np.array([0, 1, 2, 3], dtype=np.int8))
array([ 0.,  1.,  5., 25.], dtype=float32)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

NORMAL, PATH_DEVIATION, NEAR_MISS, COLLISION = 0, 1, 2, 3
SEVERITY_NAMES = ("normal", "path_deviation", "near_miss", "collision")


def severity(min_distance: np.ndarray, path_deviation: np.ndarray, *,
             path_deviation_m: float = 3.0, near_miss_m: float = 0.8,
             collision_m: float = 0.2) -> np.ndarray:
    """Severity level of each timestep from the true obstacle distance and path deviation.

    Thresholds are strict: exactly 3 m of deviation, 0.8 m or 0.2 m of clearance
    are not yet an event.
    """
    d = np.asarray(min_distance)
    dev = np.asarray(path_deviation)
    if d.shape != dev.shape:
        raise ValueError(f"path_deviation: shape {dev.shape} differs from min_distance {d.shape}")
    out = np.zeros(d.shape, dtype=np.int8)
    out[dev > path_deviation_m] = PATH_DEVIATION
    out[d < near_miss_m] = NEAR_MISS
    out[d < collision_m] = COLLISION
    return out


def cost_of(levels: np.ndarray, cost_ratio: Sequence[float] = (1.0, 5.0, 25.0)) -> np.ndarray:
    """Consequence cost of each severity level (0 for normal)."""
    if len(cost_ratio) != 3:
        raise ValueError(f"cost_ratio: needs three costs, got {list(cost_ratio)}")
    table = np.array([0.0, *cost_ratio], dtype=np.float32)
    return table[np.asarray(levels, dtype=np.int64)]


def severity_shares(levels: np.ndarray) -> dict[str, float]:
    """Fraction of timesteps at each level, keyed by :data:`SEVERITY_NAMES`."""
    levels = np.asarray(levels)
    counts = np.bincount(levels.astype(np.int64), minlength=4)[:4]
    total = max(int(levels.size), 1)
    return {name: float(c) / total for name, c in zip(SEVERITY_NAMES, counts, strict=False)}
