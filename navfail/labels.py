"""Severity labels per timestep (paper section 3.1): worst level wins.

Levels: 0 normal, 1 path deviation (> 3 m from the start-goal line), 2 near-miss
(< 0.8 m from an obstacle surface), 3 collision (< 0.2 m). Costs follow the
configured ratio (paper 1:5:25).

>>> import numpy as np
>>> severity(np.array([5.0, 0.79, 0.19, 5.0]), np.array([0.0, 0.0, 0.0, 3.1]))
array([0, 2, 3, 1], dtype=int8)
>>> cost_of(np.array([0, 1, 2, 3], dtype=np.int8))
array([ 0.,  1.,  5., 25.], dtype=float32)

The costs are one fact, :class:`CostLevels`: a table carries the levels its costs came
from, and the metrics, calibration and the weights' cost remapping read "high
severity" (near-miss and worse) and "collision" from there, not from typed numbers.

>>> levels = CostLevels((1.0, 3.0, 9.0))
>>> levels.high_severity, levels.collision
(3.0, 9.0)
>>> levels.level_of(np.array([0.0, 9.0, 3.0]))
array([0, 3, 2], dtype=int8)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from navfail.checks import ConfigError

NORMAL, PATH_DEVIATION, NEAR_MISS, COLLISION = 0, 1, 2, 3
SEVERITY_NAMES = ("normal", "path_deviation", "near_miss", "collision")
#: The paper's costs of path deviation, near-miss and collision (1:5:25).
DEFAULT_COSTS = (1.0, 5.0, 25.0)


def check_costs(name: str, costs: Sequence[float]) -> tuple[float, float, float]:
    """Three positive, non-decreasing costs (path deviation, near-miss, collision), or a
    :class:`ConfigError` naming ``name``."""
    try:
        c = tuple(float(v) for v in costs)
    except (TypeError, ValueError):
        c = ()
    if len(c) != 3 or not all(np.isfinite(v) and v > 0 for v in c) or list(c) != sorted(c):
        raise ConfigError(f"{name}: must be three positive, non-decreasing costs "
                          f"(path deviation, near-miss, collision), got "
                          f"{list(costs) if isinstance(costs, Sequence) else costs!r}")
    return c  # type: ignore[return-value]


@dataclass(frozen=True)
class CostLevels:
    """The cost of each severity level above normal (path deviation, near-miss,
    collision): three positive, non-decreasing numbers."""

    costs: tuple[float, float, float] = DEFAULT_COSTS

    def __post_init__(self) -> None:
        object.__setattr__(self, "costs", check_costs("cost_ratio", self.costs))

    @property
    def high_severity(self) -> float:
        """The smallest cost that counts as high severity: a near-miss's."""
        return self.costs[NEAR_MISS - 1]

    @property
    def collision(self) -> float:
        """A collision's cost, the largest."""
        return self.costs[COLLISION - 1]

    def of(self, levels: np.ndarray) -> np.ndarray:
        """The cost of each severity level (0 for normal), float32."""
        return cost_of(levels, self.costs)

    def level_of(self, cost: np.ndarray) -> np.ndarray:
        """The severity level of each cost; a cost that is not one of these levels' (or 0)
        is refused, never mapped to a guess."""
        c = np.asarray(cost, dtype=np.float64)
        table = np.array([0.0, *self.costs])
        match = np.isclose(c[..., None], table, rtol=1e-6, atol=0.0)
        known = match.any(axis=-1)
        if not known.all():
            bad = np.unique(c[~known])[:5].tolist()
            raise ConfigError(f"cost: {bad} are not costs of these levels (0 and "
                              f"{list(self.costs)}); the table and the cost levels disagree")
        # equal costs on two levels: the higher level, as the label rule's worst-level-wins
        return (len(table) - 1 - np.argmax(match[..., ::-1], axis=-1)).astype(np.int8)


def severity(min_distance: np.ndarray, path_deviation: np.ndarray, *,
             path_deviation_m: float = 3.0, near_miss_m: float = 0.8,
             collision_m: float = 0.2, near_miss_distance: np.ndarray | None = None
             ) -> np.ndarray:
    """Severity level of each timestep from the true obstacle distance and path deviation.

    Thresholds are strict: exactly 3 m of deviation, 0.8 m or 0.2 m of clearance
    are not yet an event. ``near_miss_distance`` (default ``min_distance``) is the
    distance the near-miss threshold reads, e.g. only what the sensors can see;
    collisions always read the true distance (contact is physical).
    """
    d = np.asarray(min_distance)
    dev = np.asarray(path_deviation)
    near = d if near_miss_distance is None else np.asarray(near_miss_distance)
    if d.shape != dev.shape or near.shape != d.shape:
        raise ConfigError(f"path_deviation / near_miss_distance: shapes {dev.shape} / "
                         f"{near.shape} differ from min_distance {d.shape}")
    out = np.zeros(d.shape, dtype=np.int8)
    out[dev > path_deviation_m] = PATH_DEVIATION
    out[near < near_miss_m] = NEAR_MISS
    out[d < collision_m] = COLLISION
    return out


def severity_for(cfg, min_distance: np.ndarray, path_deviation: np.ndarray,
                 visible_distance: np.ndarray) -> np.ndarray:
    """Severity under a simulator config's thresholds and sensing mode.

    ``sensing: paper`` labels near-misses from the true clearance (the paper's
    definition); ``sensing: sensed`` only from what the beams can see
    (``visible_distance``, the noise-free smallest beam range), so the label is
    observable by the beam features.
    """
    lb = cfg.labels
    near = visible_distance if cfg.sensing == "sensed" else None
    return severity(min_distance, path_deviation, path_deviation_m=lb.path_deviation_m,
                    near_miss_m=lb.near_miss_m, collision_m=lb.collision_m,
                    near_miss_distance=near)


def cost_of(levels: np.ndarray, cost_ratio: Sequence[float] = DEFAULT_COSTS) -> np.ndarray:
    """Consequence cost of each severity level (0 for normal)."""
    if len(cost_ratio) != 3:
        raise ConfigError(f"cost_ratio: needs three costs, got {list(cost_ratio)}")
    table = np.array([0.0, *cost_ratio], dtype=np.float32)
    return table[np.asarray(levels, dtype=np.int64)]


def severity_shares(levels: np.ndarray) -> dict[str, float]:
    """Fraction of timesteps at each level, keyed by :data:`SEVERITY_NAMES`."""
    levels = np.asarray(levels)
    counts = np.bincount(levels.astype(np.int64), minlength=4)[:4]
    total = max(int(levels.size), 1)
    return {name: float(c) / total for name, c in zip(SEVERITY_NAMES, counts, strict=False)}
