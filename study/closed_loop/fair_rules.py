"""Hand rules that read more than the 21 window features: the fair rules of the hazard
families (``python -m study.closed_loop --config-name closed_loop_families``).

A learned win in a hazard family must belong to learning, not to information the rules
were denied. Two rules need inputs the product's feature set does not hold, so they run
in the lockstep loop on the raw rows every monitor is fed (the channels of
:data:`navfail.channels.CHANNELS`), through the same :class:`AlertSource` interface,
thresholds and responses as every monitor:

- :class:`BeamTTCRule` (``rule_ttc_beams``): the smallest time to collision over the
  beams, each from its own range and range rate (a least-squares slope over the
  window): a range rate per direction, as a velocity-obstacle check reads a scan;
- :class:`ProgressRule` (``rule_progress``): too little progress towards the goal over
  a long history (about 5 s), the symptom of a stall or an oscillation in a trap.

Their score has the shape of :class:`~navfail.models.networks.RuleNet`'s: the sigmoid of
the margin past the limit, 0.5 exactly at it, so an operating point is a limit.
"""

from __future__ import annotations

import numpy as np

from navfail.channels import N_BEAMS
from study.closed_loop.lockstep import AlertSource, Tick

#: The rules of this module, by the name a families config gives them.
FAIR_RULES = ("rule_ttc_beams", "rule_progress")


def _sigmoid(z: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-z))


class _RawRule(AlertSource):
    """A rule of the last ``window`` raw rows of every episode, kept in a ring of its own
    (the channels it reads, written in place: no copy of the window per tick)."""

    kind = "rule"
    graded = True
    window = 10
    channels: slice = slice(0, 2)

    def reset(self, venv, idx, tick):
        super().reset(venv, idx, tick)
        self.dt = float(venv.cfg.world.dt)
        self.goal = np.array(venv.cfg.world.goal, dtype=np.float64)
        width = len(range(venv.n_channels)[self.channels])
        self.ring = np.zeros((len(idx), self.window, width))
        self.seen = 0

    def observe(self, tick: Tick):
        n = len(self.idx)
        self.ring[:, self.seen % self.window] = tick.rows[self.idx, self.channels]
        self.seen += 1
        live = tick.active[self.idx]
        if self.seen < self.window or not live.any():
            return np.zeros(n), live & (self.seen >= self.window)
        prob = np.zeros(n)
        rows = np.flatnonzero(live)
        heads, inverse = tick.venv.distinct(self.idx[rows])  # one score per history
        # a row of this rule's ring for each history (its rows of one history are equal;
        # a history's head may be another condition's row)
        where = np.full(tick.venv.n, -1, np.int64)
        where[tick.venv.lineage[self.idx[rows]]] = rows
        order = (self.seen + np.arange(self.window)) % self.window  # oldest first
        prob[rows] = self.score(self.ring[where[heads]][:, order])[inverse]
        return prob, live

    def score(self, rows: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError


class BeamTTCRule(_RawRule):
    """Alert while the smallest time to collision over the beams is below ``ttc_s``:
    per beam ``(range - contact_m) / closing speed``, the closing speed minus the
    least-squares slope of its range over the window (m/s), capped at ``ttc_cap_s``; a
    beam that opens or reads its maximum range has no time to collision.

    >>> import numpy as np
    >>> r = BeamTTCRule(ttc_s=2.0)
    >>> r.dt, r.window = 0.1, 3
    >>> rows = np.zeros((1, 3, 5))                   # the beams' ranges over the window
    >>> rows[0, :, :] = 5.0
    >>> rows[0, :, 2] = [1.4, 1.2, 1.0]              # the front beam closes at 2 m/s
    >>> round(float(r.ttc(rows)[0]), 6)              # (1.0 - 0.2) / 2.0
    0.4
    """

    name = "rule_ttc_beams"
    channels = slice(5, 5 + N_BEAMS)

    def __init__(self, ttc_s: float = 2.0, contact_m: float = 0.2, ttc_cap_s: float = 10.0,
                 scale_s: float = 1.0, max_range: float = 5.0, window: int = 10) -> None:
        self.ttc_s, self.contact_m, self.ttc_cap_s = float(ttc_s), float(contact_m), \
            float(ttc_cap_s)
        self.scale_s, self.max_range, self.window = float(scale_s), float(max_range), \
            int(window)

    def ttc(self, rows: np.ndarray) -> np.ndarray:
        beams = rows  # (n, w, beams)
        w = beams.shape[1]
        tc = (np.arange(w) - 0.5 * (w - 1)) * self.dt
        slope = np.tensordot(tc / (tc * tc).sum(), beams, axes=([0], [1]))  # (n, beams)
        last = beams[:, -1]
        closing = np.maximum(-slope, 1e-6)
        t = np.clip((last - self.contact_m) / closing, 0.0, self.ttc_cap_s)
        t = np.where((slope < 0) & (last < self.max_range), t, self.ttc_cap_s)
        return t.min(axis=1)

    def score(self, rows: np.ndarray) -> np.ndarray:
        return _sigmoid((self.ttc_s - self.ttc(rows)) / self.scale_s)

    def threshold_for(self, ttc_s: float) -> float:
        """The probability threshold that alerts exactly below ``ttc_s``."""
        return float(_sigmoid(np.array((self.ttc_s - ttc_s) / self.scale_s)))


class ProgressRule(_RawRule):
    """Alert while the progress towards the goal over the last ``window`` ticks (the
    drop in the distance to the goal, from the pose channels) is below
    ``progress_m``: a stall or an oscillation in a trap. (Past the goal tolerance
    nothing alerts: the mission is ending.)

    >>> import numpy as np
    >>> r = ProgressRule(progress_m=1.0, window=3)
    >>> r.goal = np.array([10.0, 0.0])
    >>> rows = np.zeros((2, 3, 2))                   # the poses (x, y) over the window
    >>> rows[0, :, 0] = [0.0, 1.0, 2.0]              # 2 m closer
    >>> rows[1, :, 0] = [0.0, 0.2, 0.1]              # stalled
    >>> r.progress(rows).round(3).tolist()
    [2.0, 0.1]
    """

    name = "rule_progress"
    channels = slice(0, 2)

    def __init__(self, progress_m: float = 1.0, scale_m: float = 0.5, window: int = 50) -> None:
        self.progress_m, self.scale_m, self.window = float(progress_m), float(scale_m), \
            int(window)

    def progress(self, rows: np.ndarray) -> np.ndarray:
        first = np.hypot(*(self.goal[:, None] - rows[:, 0].T))
        last = np.hypot(*(self.goal[:, None] - rows[:, -1].T))
        return first - last

    def score(self, rows: np.ndarray) -> np.ndarray:
        return _sigmoid((self.progress_m - self.progress(rows)) / self.scale_m)

    def threshold_for(self, progress_m: float) -> float:
        """The probability threshold that alerts exactly below ``progress_m``."""
        return float(_sigmoid(np.array((self.progress_m - progress_m) / self.scale_m)))


def fair_rule(name: str, **settings: float) -> BeamTTCRule | ProgressRule:
    """The rule ``name`` of :data:`FAIR_RULES` with ``settings``."""
    return {"rule_ttc_beams": BeamTTCRule, "rule_progress": ProgressRule}[name](**settings)


def limit_label(name: str, limit: float) -> str:
    """An operating point's name, e.g. ``ttc=2 s`` or ``progress=1 m/50 ticks``."""
    return f"ttc={limit:g} s" if name == "rule_ttc_beams" else \
        f"progress={limit:g} m/{ProgressRule().window} ticks"
