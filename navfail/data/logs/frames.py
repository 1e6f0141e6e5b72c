"""Every episode moved into one mission frame (start and goal of a reference episode)."""

from __future__ import annotations

import math

import numpy as np

from navfail.data.logs.schema import EpisodeLog, Mission


def mission_transform(start: tuple, goal: tuple, ref_start: tuple, ref_goal: tuple
                      ) -> tuple[float, float, float, float, float]:
    """The rigid motion that puts mission (start, goal) on the reference mission's line with
    the goals together: ``(cos, sin, angle, tx, ty)`` with ``p' = R p + t``.

    The 21 features read the pose only through the deviation from the start-goal line,
    the distance and bearing to the goal and the progress towards it, all of which this
    motion keeps, so episodes with different missions share one monitor frame.

    >>> c, s, a, tx, ty = mission_transform((0, 0), (1, 0), (0, 0), (0, 2))
    >>> round(a, 6), round(c * 1 - s * 0 + tx, 6), round(s * 1 + c * 0 + ty, 6)
    (1.570796, 0.0, 2.0)
    """
    if (tuple(start), tuple(goal)) == (tuple(ref_start), tuple(ref_goal)):
        return 1.0, 0.0, 0.0, 0.0, 0.0
    a = (math.atan2(ref_goal[1] - ref_start[1], ref_goal[0] - ref_start[0])
         - math.atan2(goal[1] - start[1], goal[0] - start[0]))
    c, s = math.cos(a), math.sin(a)
    tx = ref_goal[0] - (c * goal[0] - s * goal[1])
    ty = ref_goal[1] - (s * goal[0] + c * goal[1])
    return c, s, a, tx, ty


def in_frame(log: EpisodeLog, k: int, ref: Mission) -> dict[str, np.ndarray]:
    """Episode ``k``'s pose columns moved into the frame of mission ``ref``."""
    rows = log.episode_rows(k)
    m = log.missions[k]
    c, s, a, tx, ty = mission_transform(m.start, m.goal, ref.start, ref.goal)
    x, y, th = log.columns["x"][rows], log.columns["y"][rows], log.columns["theta"][rows]
    if a == 0.0 and tx == 0.0 and ty == 0.0:
        return {"x": x, "y": y, "theta": th}
    return {"x": c * x - s * y + tx, "y": s * x + c * y + ty,
            "theta": np.arctan2(np.sin(th + a), np.cos(th + a))}
