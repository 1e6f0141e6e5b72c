"""The in-memory table every model learns from: windows, features, labels, context.

:func:`build_sim_table` turns a simulated dataset into it (windows, majority
subsampling, the 21 features, the paper's optional range-feature noise);
:mod:`navfail.data.uci` builds the same table from the UCI recording.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from navfail.checks import ConfigError
from navfail.data.simulated import sim_windows
from navfail.features import (
    FEATURE_NAMES,
    FeatureExtractor,
    add_range_feature_noise,
    extract_features,
)
from navfail.sim import Episodes, SimConfig
from navfail.windows import (
    channel_names,
    channel_units,
    subsample_normals,
    window_counts,
)


@dataclass
class FeatureTable:
    """N samples: features, raw windows, labels, costs, context and groups."""

    features: np.ndarray  # float32 (N, F)
    raw: np.ndarray  # float32 (N, w, C)
    target: np.ndarray  # int8 (N,)
    cost: np.ndarray  # float32 (N,)
    severity: np.ndarray  # int8 (N,)
    V: np.ndarray  # float32 (N,)
    U_raw: np.ndarray  # float32 (N,) unscaled; scale with training-fold statistics
    P: np.ndarray  # float32 (N,)
    group: np.ndarray  # int (N,) episode id (or time-block id)
    order: np.ndarray  # int64 (N,) position in time / record row (for blocked folds)
    layout: np.ndarray | None = None  # int (N,) obstacle-map id (layout_kfold), if any
    feature_names: tuple[str, ...] = FEATURE_NAMES
    info: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.target)

    def subset(self, idx: np.ndarray) -> FeatureTable:
        kw = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        for k in ("features", "raw", "target", "cost", "severity", "V", "U_raw", "P",
                  "group", "order", "layout"):
            if kw[k] is not None:
                kw[k] = kw[k][idx]
        return FeatureTable(**kw)


def feature_extractor_for(cfg: SimConfig, window: int = 10) -> FeatureExtractor:
    """The feature extractor matching a simulator config (mission, dt, sensors) and
    window length."""
    angles = np.asarray(cfg.sensors.angles_deg, dtype=np.float64)
    return FeatureExtractor(start=cfg.world.start, goal=cfg.world.goal, dt=cfg.world.dt,
                            max_range=cfg.sensors.max_range, n_sensors=len(angles),
                            front_sensor=int(np.argmin(np.abs(angles))), window=window,
                            clearance=cfg.sensing == "paper")


def build_sim_table(episodes: Episodes, cfg: SimConfig, *, window: int = 10,
                    stride: int = 3, horizon: int = 50, n_normal: int | None = 30_000,
                    feature_noise_sigma: float = 0.0, seed: int = 0,
                    protocol: str = "group_kfold") -> FeatureTable:
    """Windows -> subsample -> features -> (optional) range-feature noise."""
    ws = sim_windows(episodes, cfg, window, stride, horizon)
    if len(ws) == 0:
        raise ConfigError(f"data.windows.window: no episode has {window} steps (longest "
                         f"{int(episodes.lengths.max()) if episodes.n_episodes else 0}); "
                         "lower the window or raise world.max_steps")
    counts_all = window_counts(ws)
    ws = ws.subset(subsample_normals(ws, n_normal, seed))
    fx = feature_extractor_for(cfg, window)
    feats = extract_features(ws.raw, fx)
    feats = add_range_feature_noise(feats, feature_noise_sigma, seed)
    return FeatureTable(
        features=feats, raw=ws.raw, target=ws.target, cost=ws.cost, severity=ws.severity,
        V=ws.V, U_raw=ws.U_raw, P=ws.P, group=ws.episode, order=ws.end_row,
        layout=ws.layout,
        info={"protocol": protocol, "sensing": cfg.sensing,
              "layouts": {"mode": cfg.layouts,
                          "distinct": len(np.unique(episodes.layout)),
                          "layout_seed": cfg.layout_seed},
              "candidate_windows": counts_all, "windows": window_counts(ws),
              "window": window, "stride": stride, "horizon": horizon,
              "feature_noise_sigma": feature_noise_sigma, "n_normal": n_normal,
              "feature_config": fx.config(), "data_fingerprint": cfg.fingerprint(seed),
              "channels": list(channel_names(fx.n_sensors, fx.clearance)),
              "channel_units": list(channel_units(fx.n_sensors, fx.clearance))},
    )
