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
>>> scripted = torch.jit.script(fx)
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import Tensor, nn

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
#: Proximity features, the "range-derived" ones the paper perturbs with noise.
RANGE_FEATURES = tuple(range(9, 15))
N_FEATURES = len(FEATURE_NAMES)
_MAD_TO_SIGMA = 1.0 / (0.6744897501960817 * math.sqrt(6.0))


class FeatureExtractor(nn.Module):
    """Raw windows ``(B, w, C)`` -> features ``(B, 21)`` (float32).

    Written for few tensor operations per call (series are stacked and reduced
    together), because a monitor calls it on one window at a time.
    """

    def __init__(self, start: tuple[float, float] = (1.0, 1.0),
                 goal: tuple[float, float] = (19.0, 19.0), dt: float = 0.1,
                 max_range: float = 5.0, front_sensor: int = 2, n_sensors: int = 5) -> None:
        super().__init__()
        self.sx, self.sy = float(start[0]), float(start[1])
        self.gx, self.gy = float(goal[0]), float(goal[1])
        self.dx, self.dy = self.gx - self.sx, self.gy - self.sy
        length = math.hypot(self.dx, self.dy)
        if length == 0:
            raise ValueError("goal: must differ from start")
        self.inv_length = 1.0 / length
        self.dt = float(dt)
        self.max_range = float(max_range)
        self.front_sensor = int(front_sensor)
        self.n_sensors = int(n_sensors)
        self.mad_to_sigma = _MAD_TO_SIGMA
        # columns of cat([mean(4), std(4), trend(4), singles(15)]) in FEATURE_NAMES order;
        # the four series are v, omega, min range, path deviation
        order = [0, 4, 12, 13, 14, 15, 16, 5, 17, 2, 18, 19, 10, 20, 21, 22, 11, 23, 24, 25, 26]
        self.register_buffer("order", torch.tensor(order, dtype=torch.long), persistent=False)

    @torch.jit.unused
    def config(self) -> dict:
        """Constructor arguments (plain types), to rebuild the extractor elsewhere."""
        return {"start": [self.sx, self.sy], "goal": [self.gx, self.gy], "dt": self.dt,
                "max_range": self.max_range, "front_sensor": self.front_sensor,
                "n_sensors": self.n_sensors}

    def extra_repr(self) -> str:
        return (f"dt={self.dt}, max_range={self.max_range}, front_sensor={self.front_sensor}, "
                f"n_sensors={self.n_sensors}")

    def forward(self, raw: Tensor) -> Tensor:
        raw = raw.to(torch.float32)
        w = raw.shape[1]
        x = raw[:, :, 0]
        y = raw[:, :, 1]
        v = raw[:, :, 3]
        om = raw[:, :, 4]
        r = raw[:, :, 5:5 + self.n_sensors]
        minr = r.min(dim=2).values
        dev = (self.dx * (y - self.sy) - self.dy * (x - self.sx)).abs() * self.inv_length
        # mean, std and least-squares trend (per second) of four series at once
        series = torch.stack([v, om, minr, dev], dim=1)  # (B, 4, w)
        mean = series.mean(dim=2)
        centred = series - mean.unsqueeze(2)
        std = (centred * centred).mean(dim=2).sqrt()
        tc = (torch.arange(w, dtype=raw.dtype, device=raw.device) - 0.5 * (w - 1)) * self.dt
        trend = (centred * tc).sum(dim=2) / (tc * tc).sum()
        acc = (v[:, 1:] - v[:, :-1]) / self.dt
        acc_mean = acc.mean(dim=1)
        acc_std = (acc - acc_mean.unsqueeze(1)).pow(2).mean(dim=1).sqrt()
        om_abs = om.abs()
        last = raw[:, -1, :]
        gx = self.gx - x
        gy = self.gy - y
        dist_first = torch.sqrt(gx[:, 0] * gx[:, 0] + gy[:, 0] * gy[:, 0])
        dist_last = torch.sqrt(gx[:, -1] * gx[:, -1] + gy[:, -1] * gy[:, -1])
        bearing = torch.atan2(gy[:, -1], gx[:, -1]) - last[:, 2]
        heading_err = torch.atan2(torch.sin(bearing), torch.cos(bearing)).abs()
        # robust sensor-noise estimate from second differences over time; readings at
        # the maximum range become NaN, so every triple touching one drops out
        rn = r.masked_fill(r >= self.max_range - 1e-4, float("nan"))
        d2 = (rn[:, 2:] - 2.0 * rn[:, 1:-1] + rn[:, :-2]).abs()
        noise = torch.nanmedian(d2.reshape(d2.shape[0], -1), dim=1).values * self.mad_to_sigma
        noise = torch.nan_to_num(noise, nan=0.0)
        singles = torch.stack([
            v[:, -1], acc_mean, acc_std, acc[:, -1], om_abs.mean(dim=1),
            om_abs.max(dim=1).values, minr.min(dim=1).values, minr[:, -1],
            r.var(dim=2, unbiased=False).mean(dim=1), last[:, 5 + self.front_sensor],
            dev[:, -1], heading_err, dist_last, dist_first - dist_last, noise,
        ], dim=1)
        # blocks: mean (0-3), std (4-7), trend (8-11), singles (12-26) -> paper order
        return torch.cat([mean, std, trend, singles], dim=1).index_select(1, self.order)


def extract_features(raw: np.ndarray, extractor: FeatureExtractor | None = None,
                     chunk: int = 65_536) -> np.ndarray:
    """Features of many raw windows, in chunks to bound memory (float32 ``(N, 21)``)."""
    fx = extractor or FeatureExtractor()
    raw = np.asarray(raw, dtype=np.float32)
    if raw.ndim != 3 or raw.shape[2] < 5 + fx.n_sensors or raw.shape[1] < 3:
        raise ValueError(f"raw: need windows (N, w >= 3, C >= {5 + fx.n_sensors}), "
                         f"got shape {raw.shape}")
    out = np.empty((raw.shape[0], N_FEATURES), dtype=np.float32)
    with torch.inference_mode():
        for a in range(0, raw.shape[0], chunk):
            out[a:a + chunk] = fx(torch.from_numpy(raw[a:a + chunk])).numpy()
    return out


def add_range_feature_noise(features: np.ndarray, sigma: float, seed: int) -> np.ndarray:
    """The paper's dataset option: Gaussian noise on the range-derived (proximity) features.

    Applied when building an offline dataset only, never inside a monitor.
    """
    if not (sigma >= 0 and math.isfinite(sigma)):
        raise ValueError(f"feature_noise_sigma: must be a finite number >= 0, got {sigma}")
    out = np.array(features, dtype=np.float32, copy=True)
    if sigma == 0:
        return out
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0, 3)))
    cols = list(RANGE_FEATURES)
    out[:, cols] += rng.normal(0.0, sigma, size=(out.shape[0], len(cols))).astype(np.float32)
    return out


def features_one_window(window: np.ndarray, start=(1.0, 1.0), goal=(19.0, 19.0),
                        dt: float = 0.1, max_range: float = 5.0, front_sensor: int = 2
                        ) -> np.ndarray:
    """The 21 features of one window with a plain per-window NumPy loop.

    The straightforward baseline for ``scripts/bench.py features`` and the
    independent reference the tests compare :class:`FeatureExtractor` with.
    """
    w = np.asarray(window, dtype=np.float64)
    x, y, th, v, om = (w[:, i] for i in range(5))
    r = w[:, 5:10]
    acc = np.diff(v) / dt
    minr = r.min(axis=1)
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
