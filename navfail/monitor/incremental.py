"""The 21 window features updated one timestep at a time, for :class:`StreamingMonitor`
(:class:`WindowStatistics`); the network side is :mod:`navfail.monitor.numpy_networks`.

A monitor fed at the control rate sees each timestep once; recomputing the whole
window on every tick (:class:`navfail.features.FeatureExtractor`, about 80 tensor
operations) costs most of a streaming call. :class:`WindowStatistics` keeps the
running sums that the features are made of instead, so a tick is a few dozen
float operations in plain Python:

- means, standard deviations and trends from running sums ``sum s``, ``sum s^2``
  and ``sum j * s`` over the window (position ``j``), updated by adding the new
  step and removing the oldest; re-summed exactly every :data:`RESYNC` ticks so
  rounding cannot drift over a long run;
- minima and maxima over the (short) buffered series;
- the sensor-noise feature from a sorted list of the window's absolute second
  differences: each tick removes the oldest triple's values and inserts the
  newest (``bisect``), and the lower median is one index.

It computes in float64 from the float32 readings the scripted extractor sees; the
two agree to float32 rounding (``tests/test_monitor.py`` checks the features and
the probabilities against the full recomputation over long streams).

>>> ws = WindowStatistics(window=3, clearance=False)
>>> [ws.push([1.0, 1.0, 0.0, 0.5, 0.0, 5.0, 5.0, 2.0, 5.0, 5.0]) for _ in range(3)][-1]
True
>>> round(ws.features()[9], 6)  # min_range_mean
2.0

Speed twin of the scripted extractor on the whole window, kept for what it buys
streaming: ``python -m benchmarks monitor`` (``StreamingMonitor.push`` 4.7-8.5x faster
than the module's whole-window ``push``).
"""

from __future__ import annotations

import math
from bisect import bisect_left, insort
from collections import deque

import numpy as np
from torch import nn

from navfail.channels import FRONT_SENSOR, MAX_RANGE, N_BEAMS
from navfail.checks import ConfigError
from navfail.features import _MAD_TO_SIGMA, extended_features

#: Ticks between exact re-summations of the running sums.
RESYNC = 1024


class WindowStatistics:
    """Running window statistics over *clean* steps (validated, no-echo at max range)."""

    def __init__(self, start: tuple[float, float] = (1.0, 1.0),
                 goal: tuple[float, float] = (19.0, 19.0), dt: float = 0.1,
                 max_range: float = MAX_RANGE, front_sensor: int = FRONT_SENSOR,
                 n_sensors: int = N_BEAMS,
                 window: int = 10, clearance: bool = False, command: bool = False,
                 history: int = 0) -> None:
        if int(window) < 3:
            raise ConfigError(f"window: must be >= 3 steps, got {window}")
        if int(history) and int(history) < int(window):
            raise ConfigError(f"history: must be 0 (none) or at least the window "
                              f"({window} steps), got {history}")
        self.w = int(window)
        self.command = bool(command)
        self.history = int(history)
        #: the steps of the monitor's input window (the history, else the window)
        self.steps = max(self.w, self.history)
        self.extended = self.command or self.history > 0
        self.dt = float(dt)
        self.sx, self.sy = float(start[0]), float(start[1])
        self.gx, self.gy = float(goal[0]), float(goal[1])
        dx, dy = self.gx - self.sx, self.gy - self.sy
        length = math.hypot(dx, dy)
        if length == 0:
            raise ConfigError("goal: must differ from start")
        self.dev_a, self.dev_b = -dy / length, dx / length  # dev = a (x - sx) + b (y - sy)
        self.front = 5 + int(front_sensor)
        self.n_sensors = int(n_sensors)
        self.clearance = bool(clearance)
        # the extractor masks readings at the maximum range by a float32 comparison
        self.noise_cut = float(np.float32(float(max_range) - 1e-4))
        c = 0.5 * (self.w - 1)
        self.trend_c = c
        self.trend_den = self.dt * sum((j - c) ** 2 for j in range(self.w))
        self.reset()

    def reset(self) -> None:
        """Forget every buffered step (start of a new episode)."""
        w = self.w
        self.rows: deque[list[float]] = deque(maxlen=w)
        # a long history: the last `steps` steps, the first repeated before it (without
        # one, the input window is `rows`)
        self.history_rows: deque[list[float]] = deque(maxlen=self.steps)
        self.pushed = 0
        # per-step series, oldest first
        self.v: deque[float] = deque(maxlen=w)
        self.om: deque[float] = deque(maxlen=w)
        self.acc: deque[float] = deque(maxlen=w - 1)
        self.minr: deque[float] = deque(maxlen=w)
        self.dev: deque[float] = deque(maxlen=w)
        self.rvar: deque[float] = deque(maxlen=w)
        self.dist: deque[float] = deque(maxlen=w)
        self.triples: deque[list[float]] = deque(maxlen=w - 2)
        self.sorted_d2: list[float] = []
        self.ticks = 0
        self._resum()

    def _resum(self) -> None:
        """Exact sums of the buffered series (no accumulated rounding)."""
        self.sv, self.qv = sum(self.v), sum(s * s for s in self.v)
        self.som, self.qom = sum(self.om), sum(s * s for s in self.om)
        self.sabs = sum(abs(s) for s in self.om)
        self.sa, self.qa = sum(self.acc), sum(s * s for s in self.acc)
        self.sm, self.tm = sum(self.minr), sum(j * s for j, s in enumerate(self.minr))
        self.sd, self.td = sum(self.dev), sum(j * s for j, s in enumerate(self.dev))
        self.srv = sum(self.rvar)

    @property
    def ready(self) -> bool:
        return len(self.rows) == self.w

    def push(self, row: list[float]) -> bool:
        """Add one clean step ``[x, y, theta, v, omega, r0.., (clearance)]``; returns
        whether a whole window is buffered."""
        w, full = self.w, len(self.rows) == self.w
        ranges = row[5:5 + self.n_sensors]
        x, y, v, om = row[0], row[1], row[3], row[4]
        minr = row[5 + self.n_sensors] if self.clearance else min(ranges)
        dev = abs(self.dev_a * (x - self.sx) + self.dev_b * (y - self.sy))
        mean_r = sum(ranges) / self.n_sensors
        rvar = sum((r - mean_r) * (r - mean_r) for r in ranges) / self.n_sensors
        dist = math.hypot(self.gx - x, self.gy - y)
        acc = (v - self.v[-1]) / self.dt if self.v else None
        # drop the oldest step's share of every sum (the deques drop it on append)
        if full:
            v0, om0, m0, d0 = self.v[0], self.om[0], self.minr[0], self.dev[0]
            self.sv -= v0
            self.qv -= v0 * v0
            self.som -= om0
            self.qom -= om0 * om0
            self.sabs -= abs(om0)
            # sum j s over the shifted window: every j falls by one, the oldest leaves
            self.sm -= m0
            self.tm -= self.sm
            self.sd -= d0
            self.td -= self.sd
            self.srv -= self.rvar[0]
            a0 = self.acc[0]
            self.sa -= a0
            self.qa -= a0 * a0
        n = len(self.minr) if not full else w - 1  # position of the new step
        self.sv += v
        self.qv += v * v
        self.som += om
        self.qom += om * om
        self.sabs += abs(om)
        self.tm += n * minr
        self.sm += minr
        self.td += n * dev
        self.sd += dev
        self.srv += rvar
        if self.steps > w:
            if not self.history_rows:
                self.history_rows.extend([row] * self.steps)
            else:
                self.history_rows.append(row)
            self.pushed += 1
        if acc is not None:
            self.sa += acc
            self.qa += acc * acc
            self.acc.append(acc)
        self.rows.append(row)
        self.v.append(v)
        self.om.append(om)
        self.minr.append(minr)
        self.dev.append(dev)
        self.rvar.append(rvar)
        self.dist.append(dist)
        if len(self.rows) >= 3:
            self._push_triple()
        self.ticks += 1
        if self.ticks % RESYNC == 0:
            self._resum()
        return len(self.rows) == w

    def _push_triple(self) -> None:
        """Second differences of the newest triple of each sensor into the sorted list."""
        if len(self.triples) == self.w - 2:
            for d in self.triples[0]:
                del self.sorted_d2[bisect_left(self.sorted_d2, d)]
        a, b, c = self.rows[-3], self.rows[-2], self.rows[-1]
        cut = self.noise_cut
        new = []
        for k in range(5, 5 + self.n_sensors):
            if a[k] < cut and b[k] < cut and c[k] < cut:
                d = abs(c[k] - 2.0 * b[k] + a[k])
                new.append(d)
                insort(self.sorted_d2, d)
        self.triples.append(new)

    @property
    def window_rows(self) -> deque[list[float]]:
        """The input window's steps, oldest first (the history where there is one)."""
        return self.history_rows if self.steps > self.w else self.rows

    def buffered(self) -> list[list[float]]:
        """The steps pushed since the last reset that are still held, oldest first: fed
        to a fresh instance, they rebuild this one's window."""
        if self.steps == self.w:
            return list(self.rows)
        return list(self.history_rows)[self.steps - min(self.pushed, self.steps):]

    def steps_needed(self) -> int:
        """How many more steps before the first features."""
        return self.w - len(self.rows)

    def features(self) -> list[float]:
        """The features of the buffered window, in :func:`navfail.features.feature_names`
        order (the 21, then the command and long-history ones where asked)."""
        base = self._base()
        if not self.extended:
            return base
        extra = extended_features(np.array(self.window_rows)[None], (self.gx, self.gy),
                                  self.dt, self.w, self.command, self.history)[0]
        return base + extra.tolist()

    def _base(self) -> list[float]:
        """The 21 features of the last ``window`` steps."""
        w = self.w
        if len(self.rows) != w:
            raise RuntimeError(f"features: {w - len(self.rows)} more steps needed")
        mv, mom, ma = self.sv / w, self.som / w, self.sa / (w - 1)
        last = self.rows[-1]
        bearing = math.atan2(self.gy - last[1], self.gx - last[0]) - last[2]
        n = len(self.sorted_d2)
        noise = self.sorted_d2[(n - 1) // 2] * _MAD_TO_SIGMA if n else 0.0
        return [
            mv, _std(self.qv / w, mv), self.v[-1],
            ma, _std(self.qa / (w - 1), ma), self.acc[-1],
            self.sabs / w, _std(self.qom / w, mom), max(abs(s) for s in self.om),
            self.sm / w, min(self.minr), self.minr[-1],
            (self.tm - self.trend_c * self.sm) / self.trend_den,
            self.srv / w, last[self.front],
            self.dev[-1], (self.td - self.trend_c * self.sd) / self.trend_den,
            abs(math.atan2(math.sin(bearing), math.cos(bearing))),
            self.dist[-1], self.dist[0] - self.dist[-1],
            noise,
        ]


def extractor_settings(monitor: nn.Module) -> dict:
    """The feature settings of a (scripted) monitor's extractor, as keyword arguments of
    :class:`WindowStatistics` (and the study's batched statistics)."""
    return window_settings(monitor.extractor, int(monitor.window))


def window_settings(fx: nn.Module, window: int) -> dict:
    """:func:`extractor_settings` of an extractor and a window length (a tree monitor's,
    which holds no scripted module)."""
    out = {"start": (float(fx.sx), float(fx.sy)), "goal": (float(fx.gx), float(fx.gy)),
           "dt": float(fx.dt), "max_range": float(fx.max_range),
           "front_sensor": int(fx.front_sensor), "n_sensors": int(fx.n_sensors),
           "window": int(window), "clearance": bool(fx.clearance)}
    # an extractor scripted before the command and history existed has neither
    command, history = bool(getattr(fx, "command", False)), int(getattr(fx, "history", 0))
    if command or history:  # the features' window, not the input's
        out.update(window=int(fx.window), command=command, history=history)
    return out


def _std(mean_square: float, mean: float) -> float:
    return math.sqrt(max(mean_square - mean * mean, 0.0))
