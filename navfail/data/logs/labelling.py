"""The project's label rule on a log: path deviation, near-miss and collision per tick."""

from __future__ import annotations

import math

import numpy as np

from navfail import labels
from navfail.channels import clean_ranges
from navfail.data.logs.schema import EpisodeLog, Labels


def _line_distance(x: np.ndarray, y: np.ndarray, a: tuple, b: tuple) -> np.ndarray:
    dx, dy = b[0] - a[0], b[1] - a[1]
    return np.abs(dx * (y - a[1]) - dy * (x - a[0])) / math.hypot(dx, dy)


def polyline_distance(x: np.ndarray, y: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Distance of each point to the polyline ``path`` (segments, ends included).

    >>> polyline_distance(np.array([1.0, 3.0]), np.array([1.0, 0.0]),
    ...                   np.array([[0.0, 0.0], [2.0, 0.0]])).tolist()
    [1.0, 1.0]
    """
    p = np.stack([x, y], axis=1)[:, None, :]
    a, b = path[:-1][None], path[1:][None]
    ab = b - a
    den = np.maximum((ab * ab).sum(-1), 1e-300)
    s = np.clip(((p - a) * ab).sum(-1) / den, 0.0, 1.0)
    q = a + s[..., None] * ab
    return np.sqrt(((p - q) ** 2).sum(-1)).min(axis=1)


def label_distances(log: EpisodeLog) -> tuple[np.ndarray, np.ndarray]:
    """Per tick: the distance the near-miss and collision labels read (``clearance``, or
    the smallest range with no echo at the maximum range) and the path deviation."""
    if "clearance" in log.columns:
        near = log.columns["clearance"]
    else:
        near = clean_ranges(log.readings, log.max_range).min(axis=1)
    dev = np.empty(log.n_ticks)
    x, y = log.columns["x"], log.columns["y"]
    for k, m in enumerate(log.missions):
        rows = log.episode_rows(k)
        dev[rows] = (_line_distance(x[rows], y[rows], m.start, m.goal) if m.path is None
                     else polyline_distance(x[rows], y[rows], m.path))
    return near, dev


def label_log(log: EpisodeLog, th: Labels) -> np.ndarray:
    """Severity level of every tick under the log's label rule (module docstring)."""
    near, dev = label_distances(log)
    out = labels.severity(near, dev, path_deviation_m=th.path_deviation_m,
                          near_miss_m=th.near_miss_m, collision_m=th.collision_m)
    if "contact" in log.columns:
        out[log.columns["contact"]] = labels.COLLISION
    return out
