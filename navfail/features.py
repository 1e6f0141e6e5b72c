"""The paper's 21 window features (section 3.6), in TorchScript-able torch.

One implementation, vectorised over a batch of raw windows ``(B, w, C)`` with
channels as :data:`navfail.windows.CHANNELS`. The same module builds the offline
dataset (:func:`extract_features`, in chunks) and runs inside the exported
monitor, so the two cannot drift apart.

The sensor-noise feature is estimated from the window's own readings, never
from the simulator's configuration: for each sensor, second differences over
time ``r[t+1] - 2 r[t] + r[t-1]`` cancel the smooth change due to motion and
leave ``6 sigma^2`` of variance for white noise; the feature is the median
absolute second difference over all sensors and steps, divided by
``0.6745 * sqrt(6)`` (a robust, MAD-style sigma), ignoring triples that touch the
maximum range (dropouts and open space carry no noise information).

>>> import torch
>>> fx = FeatureExtractor()
>>> fx(torch.zeros(4, 10, 10) + 1.0).shape
torch.Size([4, 21])
>>> from navfail.monitor.module import script
>>> scripted = script(fx)
"""

from __future__ import annotations

import math
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import torch
from torch import Tensor, nn

from navfail.channels import FRONT_SENSOR, MAX_RANGE, N_BEAMS
from navfail.checks import ConfigError

FEATURE_NAMES = (
    # motion (9)
    "speed_mean", "speed_std", "speed_current",
    "accel_mean", "accel_std", "accel_current",
    "omega_abs_mean", "omega_std", "omega_abs_max",
    # proximity (6)
    "min_range_mean", "min_range_min", "min_range_current", "min_range_trend",
    "range_variance_mean", "front_range",
    # trajectory (5)
    "path_deviation", "path_deviation_trend", "heading_error", "distance_to_goal",
    "goal_progress",
    # environmental context (1)
    "sensor_noise",
)
#: The extractor's intermediate columns by name (``FeatureExtractor._matrices``):
#: stage 1's scalars (after the ``5 w - 1`` series columns), stage 2's scalars (after
#: its ``2 w`` centred series) and the tail of ``forward``'s ``pieces``.
STAGE1 = ("v_mean", "v_last", "acc_mean", "acc_last", "goal_dx_first", "goal_dy_first",
          "goal_dx_last", "goal_dy_last", "heading_last", "front_last", "disp_x", "disp_y",
          "goal_sum_x", "goal_sum_y")
STAGE2 = ("min_range_mean", "min_range_trend", "min_range_last", "deviation_mean",
          "deviation_trend", "deviation_last", "omega_abs_mean")
TAIL = ("v_std", "omega_std", "acc_std", "min_range_std", "deviation_std", "omega_abs_max",
        "min_range_min", "range_variance", "heading_error", "distance_first",
        "distance_last", "noise", "goal_progress")
#: Which intermediate column each of the 21 features is.
FEATURE_SOURCES = {
    "speed_mean": "v_mean", "speed_std": "v_std", "speed_current": "v_last",
    "accel_mean": "acc_mean", "accel_std": "acc_std", "accel_current": "acc_last",
    "omega_abs_mean": "omega_abs_mean", "omega_std": "omega_std",
    "omega_abs_max": "omega_abs_max", "min_range_mean": "min_range_mean",
    "min_range_min": "min_range_min", "min_range_current": "min_range_last",
    "min_range_trend": "min_range_trend", "range_variance_mean": "range_variance",
    "front_range": "front_last", "path_deviation": "deviation_last",
    "path_deviation_trend": "deviation_trend", "heading_error": "heading_error",
    "distance_to_goal": "distance_last", "goal_progress": "goal_progress",
    "sensor_noise": "noise",
}


def _placement() -> tuple[list[int], list[int]]:
    """For each feature in :data:`FEATURE_NAMES` order: which part holds it (0 stage 1's
    scalars, 1 stage 2's, 2 the tail) and its offset there."""
    where = {**{n: (0, i) for i, n in enumerate(STAGE1)},
             **{n: (1, i) for i, n in enumerate(STAGE2)},
             **{n: (2, i) for i, n in enumerate(TAIL)}}
    parts = [where[FEATURE_SOURCES[f]] for f in FEATURE_NAMES]
    return [p for p, _ in parts], [o for _, o in parts]


#: Features of command tracking, appended for a monitor that reads the command channels
#: (:data:`navfail.channels.COMMAND_CHANNELS`, the last command sent): over the window,
#: the commands now, the speed the base lags its command by (mean and now), the mean
#: turn-rate tracking error, and the delay (s) that best explains the speed.
COMMAND_FEATURES = ("cmd_v_current", "cmd_omega_current", "cmd_v_residual_mean",
                    "cmd_v_residual_current", "cmd_omega_residual_abs_mean", "command_lag")
#: Features over a long history (``history`` steps, about 5 s), appended after those: the
#: goal progress and the net displacement over it, and the heading oscillation (total
#: turning minus net turning, rad), the symptoms of a stall or a trap.
HISTORY_FEATURES = ("goal_progress_long", "displacement_long", "heading_oscillation")
#: The command delays (ticks) ``command_lag`` chooses from, at most.
MAX_LAG = 5


def feature_names(command: bool = False, history: int = 0) -> tuple[str, ...]:
    """The features of an extractor, in order: the paper's 21, then the command-tracking
    features where the commands are read, then the long-history features.

    >>> len(feature_names()), len(feature_names(command=True, history=50))
    (21, 30)
    """
    return (*FEATURE_NAMES, *(COMMAND_FEATURES if command else ()),
            *(HISTORY_FEATURES if history else ()))


#: Proximity features, the "range-derived" ones the paper perturbs with noise.
RANGE_FEATURES = tuple(range(9, 15))
N_FEATURES = len(FEATURE_NAMES)
_MAD_TO_SIGMA = 1.0 / (0.6744897501960817 * math.sqrt(6.0))


class FeatureExtractor(nn.Module):
    """Raw windows ``(B, w, C)`` -> features ``(B, 21)`` (float32).

    ``command``: the last two channels are the commands, and the command-tracking
    features follow the 21 (:data:`COMMAND_FEATURES`). ``history`` (0, or at least
    ``window``): windows are ``history`` steps long; the 21 (and the command) features
    read their last ``window`` steps, the long-history features (:data:`HISTORY_FEATURES`)
    all of them. A history that starts before the episode repeats its first step
    (:func:`navfail.windows.make_windows`, the monitors' buffers).

    Written for few tensor operations per call, because a monitor calls it on one
    window at a time and each TorchScript operation costs about a microsecond:
    every feature that is linear in the window (means, trends, last values,
    centred series, goal offsets) comes out of one matrix product, the series
    that are not (minimum range, absolute deviation, absolute turn rate) go
    through a second one, all standard deviations through a third, and a last
    product puts the pieces in :data:`FEATURE_NAMES` order. The matrices are
    built for ``window`` steps; other lengths build theirs on the call.
    """

    def __init__(self, start: tuple[float, float] = (1.0, 1.0),
                 goal: tuple[float, float] = (19.0, 19.0), dt: float = 0.1,
                 max_range: float = MAX_RANGE, front_sensor: int = FRONT_SENSOR,
                 n_sensors: int = N_BEAMS,
                 window: int = 10, clearance: bool = False, command: bool = False,
                 history: int = 0) -> None:
        super().__init__()
        self.sx, self.sy = float(start[0]), float(start[1])
        self.gx, self.gy = float(goal[0]), float(goal[1])
        self.dx, self.dy = self.gx - self.sx, self.gy - self.sy
        length = math.hypot(self.dx, self.dy)
        if length == 0:
            raise ConfigError("goal: must differ from start")
        if int(window) < 3:
            raise ConfigError(f"window: must be >= 3 steps, got {window}")
        self.inv_length = 1.0 / length
        self.dt = float(dt)
        self.max_range = float(max_range)
        self.front_sensor = int(front_sensor)
        self.n_sensors = int(n_sensors)
        self.window = int(window)
        # sensing "paper": the minimum-range series is the clearance channel (last)
        self.clearance = bool(clearance)
        self.command = bool(command)
        self.history = int(history)
        if self.history != 0 and self.history < self.window:
            raise ConfigError(f"history: must be 0 (none) or at least the window "
                              f"({self.window} steps), got {history}")
        #: the steps of an input window
        self.steps = max(self.window, self.history)
        self.n_channels = 5 + self.n_sensors + int(self.clearance) + 2 * int(self.command)
        self.n_features = N_FEATURES + len(COMMAND_FEATURES) * int(self.command) \
            + len(HISTORY_FEATURES) * int(self.history > 0)
        self.max_lag = min(MAX_LAG, self.window - 2)
        # for exporters (ONNX) without nanmedian or a correct unfold: the median by sort
        # and gather, second differences by slices (same values up to rounding); off by
        # default, the TorchScript graph keeps nanmedian and unfold
        self.sort_median = False
        self.mad_to_sigma = _MAD_TO_SIGMA
        # where each feature comes from, by name (plain int lists: TorchScript reads them)
        self.place_part, self.place_offset = _placement()
        self.noise_feature = FEATURE_NAMES.index("sensor_noise")
        self.n_tail = len(TAIL)
        a1, b1, a2, m1, m2, p = self._matrices(self.window, self.n_channels)
        self.register_buffer("a1", a1, persistent=False)
        self.register_buffer("b1", b1, persistent=False)
        self.register_buffer("a2", a2, persistent=False)
        self.register_buffer("m1", m1, persistent=False)
        self.register_buffer("m2", m2, persistent=False)
        self.register_buffer("place", p, persistent=False)
        self.register_buffer("second_diff", torch.tensor([1.0, -2.0, 1.0]), persistent=False)

    @torch.jit.unused
    @classmethod
    def for_beams(cls, start: tuple[float, float], goal: tuple[float, float], dt: float,
                  max_range: float, angles_deg, window: int = 10,
                  clearance: bool = False, command: bool = False,
                  history: int = 0) -> FeatureExtractor:
        """The extractor of a sensor layout: one range channel per beam angle (degrees,
        0 ahead), the front reading the beam closest to straight ahead."""
        angles = np.asarray(angles_deg, dtype=np.float64)
        return cls(start=start, goal=goal, dt=dt, max_range=max_range, n_sensors=len(angles),
                   front_sensor=int(np.argmin(np.abs(angles))), window=window,
                   clearance=clearance, command=command, history=history)

    @torch.jit.unused
    def names(self) -> tuple[str, ...]:
        """The names of this extractor's features, in order (:func:`feature_names`)."""
        return feature_names(self.command, self.history)

    def config(self) -> dict:
        """Constructor arguments (plain types), to rebuild the extractor elsewhere (the
        command and history only where set, so older records read the same)."""
        out = {"start": [self.sx, self.sy], "goal": [self.gx, self.gy], "dt": self.dt,
               "max_range": self.max_range, "front_sensor": self.front_sensor,
               "n_sensors": self.n_sensors, "window": self.window,
               "clearance": self.clearance}
        if self.command:
            out["command"] = True
        if self.history:
            out["history"] = self.history
        return out

    def extra_repr(self) -> str:
        return (f"dt={self.dt}, max_range={self.max_range}, front_sensor={self.front_sensor}, "
                f"n_sensors={self.n_sensors}, window={self.window}, clearance={self.clearance}, "
                f"command={self.command}, history={self.history}")

    def _matrices(self, w: int, c: int) -> list[Tensor]:
        """``[A1, b1, A2, M1, M2, P]`` for windows of ``w`` steps and ``c`` channels.

        Stage 1, ``flat @ A1 + b1`` (``flat`` the window as one row): centred v, omega
        and acceleration series (``3w - 1``), signed path deviation (``w``), omega
        (``w``), then v mean, v last, acceleration mean and last, goal offsets
        (x, y) at the first and last step, heading and front range at the last.
        Stage 2, ``[min range | |deviation| | |omega|] @ A2``: centred min range and
        deviation (``2w``), then mean, trend, last of both and mean |omega|.
        ``M1`` and ``M2`` turn the squared columns of each stage into the five mean
        squares of the centred series; ``P``
        places every piece (and the noise scale) in the output.
        """
        f64 = torch.float64
        eye = torch.eye(w, dtype=f64)
        cen = eye - 1.0 / w  # centred[t] = sum_j cen[t, j] s_j (symmetric)
        tc = (torch.arange(w, dtype=f64) - 0.5 * (w - 1)) * self.dt
        trend = (tc / (tc * tc).sum()).reshape(w, 1)
        mean = torch.full((w, 1), 1.0 / w, dtype=f64)
        last = torch.zeros(w, 1, dtype=f64)
        last[w - 1, 0] = 1.0
        first = torch.zeros(w, 1, dtype=f64)
        first[0, 0] = 1.0
        # acceleration a_t = (v_{t+1} - v_t) / dt, t < w - 1, as a (w, w - 1) map of v
        acc = (eye[:, 1:] - eye[:, :-1]) / self.dt
        acc_c = acc - acc.mean(dim=1, keepdim=True)

        ex, ey, eth = self._channel(0, w, c), self._channel(1, w, c), self._channel(2, w, c)
        ev, eom = self._channel(3, w, c), self._channel(4, w, c)
        efront = self._channel(5 + self.front_sensor, w, c)
        sdev = (self.dx * ey - self.dy * ex) * self.inv_length
        # goal progress d0 - d1 without float32 cancellation (two distances of ~15 m):
        # (d0^2 - d1^2) / (d0 + d1), with d0^2 - d1^2 = (x1 - x0)(2 gx - x0 - x1) + (y ...),
        # the displacement taken straight from the window (exact for nearby positions)
        # the stage-1 scalars follow STAGE1's order (forward reads the goal offsets, heading,
        # displacement and goal sums at those positions)
        a1 = torch.cat([ev @ cen, eom @ cen, ev @ acc_c, sdev, eom, ev @ mean, ev @ last,
                        ev @ acc.mean(dim=1, keepdim=True), ev @ acc[:, -1:],
                        -ex @ first, -ey @ first, -ex @ last, -ey @ last, eth @ last,
                        efront @ last, ex @ (last - first), ey @ (last - first),
                        -ex @ (first + last), -ey @ (first + last)], dim=1)
        k1 = a1.shape[1]
        b1 = torch.zeros(k1, dtype=f64)
        b1[3 * w - 1:4 * w - 1] = (self.dy * self.sx - self.dx * self.sy) * self.inv_length
        s1 = 5 * w - 1  # first scalar column of stage 1
        b1[s1 + 4] = self.gx
        b1[s1 + 5] = self.gy
        b1[s1 + 6] = self.gx
        b1[s1 + 7] = self.gy
        b1[s1 + 12] = 2.0 * self.gx
        b1[s1 + 13] = 2.0 * self.gy
        z = torch.zeros(w, w, dtype=f64)
        zc = torch.zeros(w, 1, dtype=f64)
        minr_rows = torch.cat([cen, z, mean, trend, last, zc, zc, zc, zc], dim=1)
        dev_rows = torch.cat([z, cen, zc, zc, zc, mean, trend, last, zc], dim=1)
        om_rows = torch.cat([z, z, zc, zc, zc, zc, zc, zc, mean], dim=1)
        a2 = torch.cat([minr_rows, dev_rows, om_rows], dim=0)
        k2 = a2.shape[1]
        m1 = torch.zeros(k1, 5, dtype=f64)  # squared stage-1 columns -> mean squares
        m1[0:w, 0] = 1.0 / w  # v
        m1[w:2 * w, 1] = 1.0 / w  # omega
        m1[2 * w:3 * w - 1, 2] = 1.0 / (w - 1)  # acceleration
        m2 = torch.zeros(k2, 5, dtype=f64)  # squared stage-2 columns
        m2[0:w, 3] = 1.0 / w  # min range
        m2[w:2 * w, 4] = 1.0 / w  # deviation
        # pieces: stage 1 (k1) | stage 2 (k2) | the tail (TAIL); each feature is placed
        # by name (FEATURE_SOURCES, through place_part / place_offset)
        base = [s1, k1 + 2 * w, k1 + k2]
        n_out = len(self.place_part)
        p = torch.zeros(k1 + k2 + self.n_tail, n_out, dtype=f64)
        for j in range(n_out):
            p[base[self.place_part[j]] + self.place_offset[j], j] = 1.0
        j = self.noise_feature
        p[base[self.place_part[j]] + self.place_offset[j], j] = self.mad_to_sigma
        f32 = torch.float32
        return [a1.to(f32), b1.to(f32), a2.to(f32), m1.to(f32), m2.to(f32), p.to(f32)]

    def _channel(self, ch: int, w: int, c: int) -> Tensor:
        """``(w * c, w)``: a flattened window -> the series of channel ``ch``."""
        e = torch.zeros(w, c, w, dtype=torch.float64)
        e[:, ch, :] = torch.eye(w, dtype=torch.float64)
        return e.reshape(w * c, w)

    def forward(self, raw: Tensor) -> Tensor:
        raw = raw.to(torch.float32)
        full = raw
        if self.history > 0:  # the 21 read the last `window` steps of the history
            raw = raw[:, raw.shape[1] - self.window:]
        b, w, c = raw.shape[0], raw.shape[1], raw.shape[2]
        if w == self.window and c == self.n_channels:
            a1, b1, a2, m1, m2, p = self.a1, self.b1, self.a2, self.m1, self.m2, self.place
        else:
            a1, b1, a2, m1, m2, p = self._matrices(w, c)
        s1 = 5 * w - 1
        lin1 = torch.addmm(b1, raw.reshape(b, w * c), a1)
        r = raw[:, :, 5:5 + self.n_sensors]
        if self.clearance:
            minr = raw[:, :, 5 + self.n_sensors]
        else:
            minr = r.amin(dim=2)
        om_abs = lin1[:, 4 * w - 1:s1].abs()
        lin2 = torch.mm(torch.cat([minr, lin1[:, 3 * w - 1:4 * w - 1].abs(), om_abs], dim=1),
                        a2)
        # mean squares of the five centred series (m1 reads stage 1, m2 stage 2)
        std = torch.addmm(torch.mm(lin1 * lin1, m1), lin2 * lin2, m2).sqrt()
        # STAGE1 offsets: 4-7 goal offsets (first x, y; last x, y), 8 heading, 10-11
        # displacement, 12-13 goal sums
        bearing = torch.atan2(lin1[:, s1 + 7:s1 + 8], lin1[:, s1 + 6:s1 + 7]) \
            - lin1[:, s1 + 8:s1 + 9]
        heading_err = torch.atan2(torch.sin(bearing), torch.cos(bearing)).abs()
        dist = torch.linalg.vector_norm(lin1[:, s1 + 4:s1 + 8].reshape(b, 2, 2), dim=2)
        progress = (lin1[:, s1 + 10:s1 + 12] * lin1[:, s1 + 12:s1 + 14]).sum(
            dim=1, keepdim=True) / dist.sum(dim=1, keepdim=True).clamp_min(1e-12)
        # robust sensor-noise estimate from second differences over time; readings at
        # the maximum range become NaN, so every triple touching one drops out
        rn = r.masked_fill(r >= self.max_range - 1e-4, float("nan"))
        if self.sort_median:  # portable: slices (unfold does not export to ONNX correctly)
            flat = (rn[:, 2:] - 2.0 * rn[:, 1:-1] + rn[:, :-2]).abs().reshape(b, -1)
        else:
            flat = (rn.unfold(1, 3, 1) @ self.second_diff).abs().reshape(b, -1)
        if self.sort_median:  # the lower median of the non-NaN values, as nanmedian
            nan = torch.isnan(flat)
            srt = torch.where(nan, torch.full_like(flat, float("inf")), flat).sort(dim=1).values
            k = (~nan).sum(dim=1, keepdim=True)
            med = srt.gather(1, torch.clamp(torch.div(k - 1, 2, rounding_mode="floor"), min=0))
            noise = torch.where(k > 0, med, torch.zeros_like(med))
        else:
            noise = torch.nan_to_num(torch.nanmedian(flat, dim=1, keepdim=True).values, nan=0.0)
        # variance across sensors, centred by hand: aten::var over a 5-wide last dimension
        # takes a slow per-row path (7x slower at batch 300)
        rc = r - r.mean(dim=2, keepdim=True)
        pieces = torch.cat([lin1, lin2, std, om_abs.amax(dim=1, keepdim=True),
                            minr.amin(dim=1, keepdim=True),
                            (rc * rc).mean(dim=2).mean(dim=1, keepdim=True),
                            heading_err, dist, noise, progress], dim=1)
        out = torch.mm(pieces, p)
        if self.command or self.history > 0:
            out = torch.cat([out, self._extended(raw, full)], dim=1)
        return out

    def _extended(self, raw: Tensor, full: Tensor) -> Tensor:
        """The command-tracking features of the window ``raw`` and the long-history ones
        of ``full``, as :func:`extended_features` defines them."""
        parts: list[Tensor] = []
        c = raw.shape[2]
        if self.command:
            v, om = raw[:, :, 3], raw[:, :, 4]
            cv, com = raw[:, :, c - 2], raw[:, :, c - 1]
            res = cv - v
            # the delay that best explains the speed, in float64 (a choice among values)
            vd, cd = v.to(torch.float64), cv.to(torch.float64)
            w, k_max = v.shape[1], self.max_lag
            errs = [((vd[:, k_max:] - cd[:, k_max - k:w - k]) ** 2).mean(dim=1)
                    for k in range(k_max + 1)]
            lag = torch.stack(errs, dim=1).argmin(dim=1).to(torch.float32) * self.dt
            parts += [cv[:, -1:], com[:, -1:], res.mean(dim=1, keepdim=True), res[:, -1:],
                      (com - om).abs().mean(dim=1, keepdim=True), lag.unsqueeze(1)]
        if self.history > 0:
            x, y, th = full[:, :, 0], full[:, :, 1], full[:, :, 2]
            # lengths by sqrt, not hypot: hypot has no ONNX form
            d_first = ((self.gx - x[:, 0]) ** 2 + (self.gy - y[:, 0]) ** 2).sqrt()
            d_last = ((self.gx - x[:, -1]) ** 2 + (self.gy - y[:, -1]) ** 2).sqrt()
            moved = ((x[:, -1] - x[:, 0]) ** 2 + (y[:, -1] - y[:, 0]) ** 2).sqrt()
            step = th[:, 1:] - th[:, :-1]
            step = torch.atan2(torch.sin(step), torch.cos(step))
            parts += [(d_first - d_last).unsqueeze(1), moved.unsqueeze(1),
                      (step.abs().sum(dim=1) - step.sum(dim=1).abs()).unsqueeze(1)]
        return torch.cat(parts, dim=1)


def extract_features(raw: np.ndarray, extractor: FeatureExtractor | None = None,
                     chunk: int = 65_536) -> np.ndarray:
    """Features of many raw windows, in chunks to bound memory (float32 ``(N, 21)``).

    The same bytes on every run and thread count: each chunk is computed on one thread
    (one multi-threaded call gave other last bits of three std features in 5 of 30 runs
    on a 2-core machine, ``docs/features.md``), the chunks side by side on up to
    ``torch.get_num_threads()`` threads. The torch thread count is 1 meanwhile.
    """
    fx = extractor or FeatureExtractor()
    raw = np.asarray(raw, dtype=np.float32)
    least = fx.steps if fx.history else 3
    if raw.ndim != 3 or raw.shape[2] < fx.n_channels or raw.shape[1] < least:
        raise ConfigError(f"raw: need windows (N, w >= {least}, C >= {fx.n_channels}), "
                         f"got shape {raw.shape}")
    out = np.empty((raw.shape[0], fx.n_features), dtype=np.float32)

    def one(a: int) -> None:
        with torch.inference_mode():
            out[a:a + chunk] = fx(torch.from_numpy(raw[a:a + chunk])).numpy()

    starts = range(0, raw.shape[0], chunk)
    with _ONE_THREAD:  # the thread count is the process's: one caller at a time
        threads = torch.get_num_threads()
        torch.set_num_threads(1)
        try:
            if threads > 1 and len(starts) > 1:
                with ThreadPoolExecutor(min(threads, len(starts))) as pool:
                    list(pool.map(one, starts))
            else:
                for a in starts:
                    one(a)
        finally:
            torch.set_num_threads(threads)
    return out


_ONE_THREAD = threading.Lock()


def extended_features(rows: np.ndarray, goal: tuple[float, float], dt: float, window: int,
                      command: bool, history: int) -> np.ndarray:
    """The command-tracking and long-history features (float64 ``(n, k)``) of ``n``
    clean windows ``rows`` ``(n, max(window, history), C)``, in :func:`feature_names`
    order after the 21: the NumPy twin of :class:`FeatureExtractor`'s, for the streaming
    and batched statistics and as the tests' reference.

    >>> rows = np.zeros((1, 10, 12))
    >>> rows[0, :, 10] = 1.0                      # commanded 1 m/s, standing still
    >>> extended_features(rows, (19.0, 19.0), 0.1, 10, True, 0)[0, :4].tolist()
    [1.0, 0.0, 1.0, 1.0]
    """
    r = np.asarray(rows, dtype=np.float64)
    parts = []
    if command:
        win = r[:, r.shape[1] - window:]
        v, om, cv, com = win[:, :, 3], win[:, :, 4], win[:, :, -2], win[:, :, -1]
        res = cv - v
        k_max = min(MAX_LAG, window - 2)
        errs = np.stack([((v[:, k_max:] - cv[:, k_max - k:window - k]) ** 2).mean(axis=1)
                         for k in range(k_max + 1)], axis=1)
        parts += [cv[:, -1], com[:, -1], res.mean(axis=1), res[:, -1],
                  np.abs(com - om).mean(axis=1), errs.argmin(axis=1) * dt]
    if history:
        x, y, th = r[:, :, 0], r[:, :, 1], r[:, :, 2]
        gx, gy = goal
        step = np.diff(th, axis=1)
        step = np.arctan2(np.sin(step), np.cos(step))
        parts += [np.hypot(gx - x[:, 0], gy - y[:, 0]) - np.hypot(gx - x[:, -1], gy - y[:, -1]),
                  np.hypot(x[:, -1] - x[:, 0], y[:, -1] - y[:, 0]),
                  np.abs(step).sum(axis=1) - np.abs(step.sum(axis=1))]
    return np.stack(parts, axis=1) if parts else np.zeros((len(r), 0))


def add_range_feature_noise(features: np.ndarray, sigma: float, seed: int) -> np.ndarray:
    """The paper's dataset option: Gaussian noise on the range-derived (proximity) features.

    Applied when building an offline dataset only, never inside a monitor.
    """
    if not (sigma >= 0 and math.isfinite(sigma)):
        raise ConfigError(f"feature_noise_sigma: must be a finite number >= 0, got {sigma}")
    out = np.array(features, dtype=np.float32, copy=True)
    if sigma == 0:
        return out
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0, 3)))
    cols = list(RANGE_FEATURES)
    out[:, cols] += rng.normal(0.0, sigma, size=(out.shape[0], len(cols))).astype(np.float32)
    return out


def features_one_window(window: np.ndarray, start=(1.0, 1.0), goal=(19.0, 19.0),
                        dt: float = 0.1, max_range: float = MAX_RANGE,
                        front_sensor: int = FRONT_SENSOR,
                        clearance: bool = False) -> np.ndarray:
    """The 21 features of one window with a plain per-window NumPy loop.

    The straightforward baseline for ``python -m benchmarks features`` and the
    independent reference the tests compare :class:`FeatureExtractor` with.
    """
    w = np.asarray(window, dtype=np.float64)
    x, y, th, v, om = (w[:, i] for i in range(5))
    r = w[:, 5:10]
    acc = np.diff(v) / dt
    minr = w[:, 10] if clearance else r.min(axis=1)
    t = np.arange(len(v)) * dt

    def slope(z):
        return np.polyfit(t, z, 1)[0]

    s, g = np.asarray(start), np.asarray(goal)
    d = g - s
    dev = np.abs(d[0] * (y - s[1]) - d[1] * (x - s[0])) / np.hypot(*d)
    dist = np.hypot(g[0] - x, g[1] - y)
    b = np.arctan2(g[1] - y[-1], g[0] - x[-1]) - th[-1]
    d2 = []
    for k in range(r.shape[1]):
        for i in range(1, len(v) - 1):
            trip = r[i - 1:i + 2, k]
            if np.all(trip < max_range - 1e-4):
                d2.append(abs(trip[2] - 2 * trip[1] + trip[0]))
    # torch.nanmedian takes the lower of the two middle values; so does this
    noise = np.sort(d2)[(len(d2) - 1) // 2] * _MAD_TO_SIGMA if d2 else 0.0
    return np.array([
        v.mean(), v.std(), v[-1], acc.mean(), acc.std(), acc[-1],
        np.abs(om).mean(), om.std(), np.abs(om).max(),
        minr.mean(), minr.min(), minr[-1], slope(minr), r.var(axis=1).mean(),
        r[-1, front_sensor], dev[-1], slope(dev), abs(np.arctan2(np.sin(b), np.cos(b))),
        dist[-1], dist[0] - dist[-1], noise,
    ])
