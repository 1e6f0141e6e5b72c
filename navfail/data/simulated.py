"""Simulated datasets, built once and cached by a hash of their configuration."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from navfail import labels
from navfail.data import cache
from navfail.sim import Episodes, SimConfig, simulate
from navfail.windows import (
    WindowConfig,
    WindowSet,
    make_windows,
    subsample_normals,
    window_counts,
)


def cache_path(cfg: SimConfig, seed: int, cache_dir: str | Path) -> Path:
    """Where dataset (cfg, seed) is cached: ``<cache_dir>/<name>-<fingerprint>.npz``."""
    return Path(cache_dir) / f"{cfg.name}-{cfg.fingerprint(seed)}.npz"


def load_episodes(cfg: SimConfig, seed: int, cache_dir: str | Path | None
                  ) -> tuple[Episodes, bool]:
    """Simulate dataset (cfg, seed), or load it from ``cache_dir``; returns (episodes, hit)."""
    if cache_dir is None:
        return simulate(cfg, seed), False
    fp = cfg.fingerprint(seed)

    def build() -> tuple[dict[str, np.ndarray], dict]:
        ep = simulate(cfg, seed)
        return ep.arrays(), {"fingerprint": fp,
                             "configuration_names": list(ep.configuration_names)}

    arrays, meta, hit = cache.load_or_build(cache_path(cfg, seed, cache_dir), build,
                                            expect_meta={"fingerprint": fp})
    return Episodes(configuration_names=tuple(meta["configuration_names"]), **arrays), hit


def label_episodes(ep: Episodes, cfg: SimConfig) -> np.ndarray:
    """Severity level of every timestep under the configured thresholds."""
    lb = cfg.labels
    return labels.severity(ep.min_distance, ep.path_deviation,
                           path_deviation_m=lb.path_deviation_m,
                           near_miss_m=lb.near_miss_m, collision_m=lb.collision_m)


def sim_windows(ep: Episodes, cfg: SimConfig, window: int, stride: int, horizon: int
                ) -> WindowSet:
    """Labelled windows of simulated episodes, with the config's costs and scales."""
    return make_windows(ep, label_episodes(ep, cfg), window=window, stride=stride,
                        horizon=horizon, cost_ratio=cfg.labels.cost_ratio,
                        v_max=cfg.robot.v_max, max_range=cfg.sensors.max_range)


def summarize(ep: Episodes, cfg: SimConfig) -> dict:
    """Dataset summary: sizes, severity shares, contacts, per-configuration breakdown."""
    levels = label_episodes(ep, cfg)
    last = ep.offsets[1:] - 1
    starts = ep.offsets[:-1]
    closest = (np.minimum.reduceat(ep.min_distance, starts) if ep.n_steps
               else np.zeros(0, dtype=np.float32))
    contact = closest < cfg.labels.collision_m  # any step in contact, not only the last
    reached = ep.distance_to_goal[last] < cfg.world.goal_tolerance
    per_conf = {}
    ep_conf = ep.configuration[ep.offsets[:-1]]
    for c, name in enumerate(ep.configuration_names):
        rows = ep.configuration == c
        per_conf[name] = {
            "episodes": int((ep_conf == c).sum()),
            "shares": labels.severity_shares(levels[rows]),
        }
    return {
        "episodes": ep.n_episodes,
        "timesteps": ep.n_steps,
        "shares": labels.severity_shares(levels),
        "episodes_in_contact": int(contact.sum()),
        "episodes_ending_in_contact": int((ep.min_distance[last] < cfg.labels.collision_m).sum()),
        "collision_timesteps": int((levels == labels.COLLISION).sum()),
        "episodes_reaching_goal": int(reached.sum()),
        "mean_episode_length": float(ep.lengths.mean()) if ep.n_episodes else 0.0,
        "per_configuration": per_conf,
    }


def summarize_windows(ep: Episodes, cfg: SimConfig, wcfg: WindowConfig, seed: int) -> dict:
    """Window counts and shares before and after majority-class subsampling."""
    ws = sim_windows(ep, cfg, wcfg.window, wcfg.stride, wcfg.horizon)
    sub = ws.subset(subsample_normals(ws, wcfg.n_normal, seed))
    return {"config": {"window": wcfg.window, "stride": wcfg.stride, "horizon": wcfg.horizon,
                       "n_normal": wcfg.n_normal},
            "candidate": window_counts(ws), "subsampled": window_counts(sub)}
