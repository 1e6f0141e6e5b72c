"""The 21 window features of many streams that advance together, for the lockstep
closed loop: :class:`BatchWindowStatistics`, over one compiled pass over a ring of rows.

Each stream's last ``w`` clean rows sit in a ring ``(n, w, C)`` (float32, slot
``t % w`` holds tick ``t``); :func:`window_features` reads the rows of the streams it is
asked for, oldest first, and computes the features exactly as
:func:`navfail.features.features_one_window` defines them, in float64, one stream per
parallel iteration (so the result does not depend on the number of threads).

Speed twin of :class:`~navfail.monitor.incremental.WindowStatistics` for many streams,
kept for the lockstep closed loop: ``python -m benchmarks closed_loop`` (the MLP monitor
98.6x the one-episode loop's monitored steps per second).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from navfail.channels import FRONT_SENSOR, MAX_RANGE, N_BEAMS
from navfail.features import _MAD_TO_SIGMA, MAX_LAG
from navfail.monitor.incremental import WindowStatistics
from navfail.monitor.inputs import clean_array


@nb.njit(cache=True)
def lower_median(a: np.ndarray, k: int) -> float:
    """The element at index ``(k - 1) // 2`` of ``sorted(a[:k])``, sorting ``a[:k]`` in
    place by insertion: for the few dozen values of a window, faster than ``np.sort``."""
    for i in range(1, k):
        x = a[i]
        j = i - 1
        while j >= 0 and a[j] > x:
            a[j + 1] = a[j]
            j -= 1
        a[j + 1] = x
    return a[(k - 1) // 2]


@nb.njit(cache=True, parallel=True)
def window_features(ring: np.ndarray, count: int, rows: np.ndarray, consts: np.ndarray,
                    front: int, n_sensors: int, clearance: bool, out: np.ndarray) -> None:
    """Features of streams ``rows`` into ``out[i]`` for ``rows[i]``; ``consts`` holds
    ``sx, sy, gx, gy, dev_a, dev_b, dt, noise_cut, mad_to_sigma``."""
    n_rows, w = len(rows), ring.shape[1]
    sx, sy, gx, gy = consts[0], consts[1], consts[2], consts[3]
    dev_a, dev_b, dt, cut, mad = consts[4], consts[5], consts[6], consts[7], consts[8]
    c = 0.5 * (w - 1)
    den = 0.0
    for j in range(w):
        den += (j - c) * (j - c)
    den *= dt
    for i in nb.prange(n_rows):
        e = rows[i]
        v = np.empty(w)
        om = np.empty(w)
        minr = np.empty(w)
        dev = np.empty(w)
        dist = np.empty(w)
        spread = np.empty(w)
        d2 = np.empty((w - 2) * n_sensors)
        k = 0
        for j in range(w):
            r = ring[e, (count + j) % w]
            x, y = np.float64(r[0]), np.float64(r[1])
            v[j] = r[3]
            om[j] = r[4]
            m = np.float64(r[5])
            s1 = 0.0
            for q in range(n_sensors):
                val = np.float64(r[5 + q])
                s1 += val
                if val < m:
                    m = val
            mean = s1 / n_sensors
            s2 = 0.0
            for q in range(n_sensors):
                d = np.float64(r[5 + q]) - mean
                s2 += d * d
            spread[j] = s2 / n_sensors
            minr[j] = np.float64(r[5 + n_sensors]) if clearance else m
            dev[j] = abs(dev_a * (x - sx) + dev_b * (y - sy))
            dist[j] = math.hypot(gx - x, gy - y)
            if j >= 2:
                a_ = ring[e, (count + j - 2) % w]
                b_ = ring[e, (count + j - 1) % w]
                for q in range(n_sensors):
                    ra, rb, rc = (np.float64(a_[5 + q]), np.float64(b_[5 + q]),
                                  np.float64(r[5 + q]))
                    if ra < cut and rb < cut and rc < cut:
                        d2[k] = abs(rc - 2.0 * rb + ra)
                        k += 1
        last = ring[e, (count + w - 1) % w]
        sv = 0.0
        som = 0.0
        saom = 0.0
        maom = 0.0
        sm = 0.0
        mm = minr[0]
        tm = 0.0
        td = 0.0
        ssp = 0.0
        for j in range(w):
            sv += v[j]
            som += om[j]
            a = abs(om[j])
            saom += a
            if a > maom:
                maom = a
            sm += minr[j]
            if minr[j] < mm:
                mm = minr[j]
            tm += (j - c) * minr[j]
            td += (j - c) * dev[j]
            ssp += spread[j]
        mv, mom = sv / w, som / w
        qv = 0.0
        qom = 0.0
        for j in range(w):
            qv += (v[j] - mv) * (v[j] - mv)
            qom += (om[j] - mom) * (om[j] - mom)
        sa = 0.0
        for j in range(1, w):
            sa += (v[j] - v[j - 1]) / dt
        ma = sa / (w - 1)
        qa = 0.0
        for j in range(1, w):
            d = (v[j] - v[j - 1]) / dt - ma
            qa += d * d
        bearing = math.atan2(gy - np.float64(last[1]), gx - np.float64(last[0])) \
            - np.float64(last[2])
        noise = 0.0
        if k > 0:
            noise = lower_median(d2, k) * mad
        o = out[i]
        o[0] = mv
        o[1] = math.sqrt(qv / w)
        o[2] = v[w - 1]
        o[3] = ma
        o[4] = math.sqrt(qa / (w - 1))
        o[5] = (v[w - 1] - v[w - 2]) / dt
        o[6] = saom / w
        o[7] = math.sqrt(qom / w)
        o[8] = maom
        o[9] = sm / w
        o[10] = mm
        o[11] = minr[w - 1]
        o[12] = tm / den
        o[13] = ssp / w
        o[14] = last[front]
        o[15] = dev[w - 1]
        o[16] = td / den
        o[17] = abs(math.atan2(math.sin(bearing), math.cos(bearing)))
        o[18] = dist[w - 1]
        o[19] = dist[0] - dist[w - 1]
        o[20] = noise


@nb.njit(cache=True, parallel=True)
def extended_window_features(long: np.ndarray, count: int, rows: np.ndarray, gx: float,
                             gy: float, dt: float, window: int, max_lag: int, command: bool,
                             history: bool, out: np.ndarray) -> None:
    """The command-tracking and long-history features of streams ``rows`` into ``out``,
    read from their rings ``long`` ``(n, steps, C)`` (slot ``t % steps`` holds tick
    ``t``), as :func:`navfail.features.extended_features` defines them, in float64, one
    stream per parallel iteration."""
    steps, c = long.shape[1], long.shape[2]
    first = count % steps  # the oldest slot
    for i in nb.prange(len(rows)):
        e = rows[i]
        k = 0
        if command:
            v = np.empty(window)
            om = np.empty(window)
            cv = np.empty(window)
            com = np.empty(window)
            for j in range(window):
                r = long[e, (first + steps - window + j) % steps]
                v[j], om[j] = np.float64(r[3]), np.float64(r[4])
                cv[j], com[j] = np.float64(r[c - 2]), np.float64(r[c - 1])
            sres = 0.0
            sw = 0.0
            for j in range(window):
                sres += cv[j] - v[j]
                sw += abs(com[j] - om[j])
            best, lag = np.inf, 0
            for q in range(max_lag + 1):
                err = 0.0
                for t in range(max_lag, window):
                    d = v[t] - cv[t - q]
                    err += d * d
                err /= window - max_lag
                if err < best:
                    best, lag = err, q
            out[i, 0] = cv[window - 1]
            out[i, 1] = com[window - 1]
            out[i, 2] = sres / window
            out[i, 3] = cv[window - 1] - v[window - 1]
            out[i, 4] = sw / window
            out[i, 5] = lag * dt
            k = 6
        if history:
            a = long[e, first]
            b = long[e, (first + steps - 1) % steps]
            ax, ay = np.float64(a[0]), np.float64(a[1])
            bx, by = np.float64(b[0]), np.float64(b[1])
            total = 0.0
            net = 0.0
            prev = np.float64(a[2])
            for j in range(1, steps):
                th = np.float64(long[e, (first + j) % steps, 2])
                d = th - prev
                d = math.atan2(math.sin(d), math.cos(d))
                total += abs(d)
                net += d
                prev = th
            out[i, k] = math.hypot(gx - ax, gy - ay) - math.hypot(gx - bx, gy - by)
            out[i, k + 1] = math.hypot(bx - ax, by - ay)
            out[i, k + 2] = total - abs(net)


class BatchWindowStatistics:
    """The 21 features (and, where asked, the command-tracking and long-history ones)
    of many streams that advance together (one row each per tick),
    vectorised over the streams: the batched counterpart of :class:`WindowStatistics`
    for the lockstep closed loop.

    Each tick writes the new rows into one slot of a ring ``(n, w, C)`` (no shifting);
    the features are one compiled pass over the rings of the streams asked for
    (:func:`window_features`, one stream per parallel
    iteration). Rows must be clean (:meth:`clean` applies the monitor's rules). Float64
    from the float32 rows; equal to :class:`~navfail.features.FeatureExtractor` up to
    float32 rounding (``tests/test_monitor.py``).

    >>> bs = BatchWindowStatistics(n=2, window=3)
    >>> row = np.array([[1.0, 1.0, 0.0, 0.5, 0.0, 5.0, 5.0, 2.0, 5.0, 5.0]] * 2)
    >>> [bs.push(row) for _ in range(3)][-1]
    True
    >>> bs.features()[:, 9].round(6).tolist()  # min_range_mean
    [2.0, 2.0]
    """

    def __init__(self, n: int, start: tuple[float, float] = (1.0, 1.0),
                 goal: tuple[float, float] = (19.0, 19.0), dt: float = 0.1,
                 max_range: float = MAX_RANGE, front_sensor: int = FRONT_SENSOR,
                 n_sensors: int = N_BEAMS,
                 window: int = 10, clearance: bool = False, command: bool = False,
                 history: int = 0) -> None:
        one = WindowStatistics(start, goal, dt, max_range, front_sensor, n_sensors, window,
                               clearance, command, history)  # the same checks and constants
        self.n, self.w = int(n), one.w
        self.front, self.n_sensors, self.clearance = one.front, one.n_sensors, one.clearance
        self.command, self.history, self.steps = one.command, one.history, one.steps
        self.goal = (one.gx, one.gy)
        self.dt = one.dt
        #: the channels it reads: the first of a row (commands, where read, end a row)
        self.width = 5 + self.n_sensors + int(self.clearance) + 2 * int(self.command)
        self.max_range = float(max_range)
        self.consts = np.array([one.sx, one.sy, one.gx, one.gy, one.dev_a, one.dev_b,
                                one.dt, one.noise_cut, _MAD_TO_SIGMA])
        self.reset()

    def reset(self) -> None:
        """Forget every buffered step (all streams start a new episode)."""
        self.ring = np.zeros((self.n, self.w, 5 + self.n_sensors + int(self.clearance)),
                             dtype=np.float32)
        # the command and long-history features read the last `steps` rows, whole
        self.long = (np.zeros((self.n, self.steps, self.width), dtype=np.float32)
                     if self.command or self.history else None)
        self.count = 0

    def clean(self, rows: np.ndarray) -> np.ndarray:
        """The monitor's input rules (:func:`navfail.monitor.inputs.clean_array`) on the
        channels it reads of ``(n, C)`` rows."""
        return clean_array(np.asarray(rows)[:, :self.width], self.max_range,
                           n_command=2 if self.command else 0)

    @property
    def ready(self) -> bool:
        return self.count >= self.w

    def push(self, rows: np.ndarray) -> bool:
        """Add one clean step of every stream, ``(n, C)``; returns whether a whole window
        is buffered."""
        self.ring[:, self.count % self.w] = rows[:, :self.ring.shape[2]]
        if self.long is not None:
            if self.count == 0:  # a history from before the start repeats the first row
                self.long[:] = rows[:, None, :self.width]
            self.long[:, self.count % self.steps] = rows[:, :self.width]
        self.count += 1
        return self.ready

    def features(self, rows: np.ndarray | None = None) -> np.ndarray:
        """The 21 features of every stream's buffered window (or of the streams ``rows``),
        ``(n, 21)`` float64."""
        if not self.ready:
            raise RuntimeError(f"features: {self.w - self.count} more steps needed")
        idx = np.arange(self.n) if rows is None else np.asarray(rows, dtype=np.int64)
        out = np.empty((len(idx), 21))
        window_features(self.ring, self.count, idx, self.consts, self.front, self.n_sensors,
                        self.clearance, out)
        if self.long is None:
            return out
        extra = np.empty((len(idx), 6 * int(self.command) + 3 * int(self.history > 0)))
        extended_window_features(self.long, self.count, idx, self.goal[0], self.goal[1],
                                 self.dt, self.w, min(MAX_LAG, self.w - 2), self.command,
                                 self.history > 0, extra)
        return np.concatenate([out, extra], axis=1)
