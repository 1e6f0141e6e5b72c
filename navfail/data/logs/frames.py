"""Every episode moved into one mission frame (start and goal of a reference episode)."""

from __future__ import annotations

import numpy as np

from navfail.data.logs.schema import EpisodeLog, Mission
from navfail.mission import mission_transform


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
