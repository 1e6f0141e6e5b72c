"""The mission frame: a monitor's features read the pose relative to the start and goal
of the mission it was trained on (``feature_config``'s ``start`` and ``goal``; the
simulator's (1, 1) -> (19, 19)). A robot on another mission, or in another odometry
frame, is moved into that frame by the rigid motion that puts its start-goal line on the
training one, goals together. The features read the pose only through the deviation
from the start-goal line, the distance and bearing to the goal and the progress towards
it, which this motion keeps.

>>> to_frame = MissionFrame((0.0, 0.0), (18.0, 0.0), (1.0, 1.0), (19.0, 19.0))
>>> [round(v, 6) for v in to_frame.pose(18.0, 0.0, 0.0)]   # the goal goes to the goal
[19.0, 19.0, 0.785398]
"""

from __future__ import annotations

import math
from collections.abc import Sequence


def mission_transform(start: Sequence[float], goal: Sequence[float],
                      ref_start: Sequence[float], ref_goal: Sequence[float]
                      ) -> tuple[float, float, float, float, float]:
    """The rigid motion that puts mission (start, goal) on the reference mission's line with
    the goals together: ``(cos, sin, angle, tx, ty)`` with ``p' = R p + t``.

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


class MissionFrame:
    """Poses of mission ``(start, goal)`` moved into the frame of the reference mission
    (the monitor's training mission)."""

    def __init__(self, start: Sequence[float], goal: Sequence[float],
                 ref_start: Sequence[float], ref_goal: Sequence[float]) -> None:
        self.start, self.goal = tuple(map(float, start)), tuple(map(float, goal))
        if len(self.start) != 2 or len(self.goal) != 2:
            raise ValueError("mission: give ((start_x, start_y), (goal_x, goal_y)) in metres")
        if not all(math.isfinite(v) for v in (*self.start, *self.goal)):
            raise ValueError(f"mission: start {self.start} and goal {self.goal} must be finite")
        if self.start == self.goal:
            raise ValueError(f"mission: the goal {self.goal} must differ from the start")
        self.c, self.s, self.angle, self.tx, self.ty = mission_transform(
            self.start, self.goal, ref_start, ref_goal)
        self.identity = (self.angle, self.tx, self.ty) == (0.0, 0.0, 0.0)

    def pose(self, x: float, y: float, theta: float) -> tuple[float, float, float]:
        """``(x, y, theta)`` in the reference frame (theta wrapped to (-pi, pi])."""
        if self.identity:
            return x, y, theta
        t = theta + self.angle
        return (self.c * x - self.s * y + self.tx, self.s * x + self.c * y + self.ty,
                math.atan2(math.sin(t), math.cos(t)))
