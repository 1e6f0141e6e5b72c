"""Simulated datasets, built once and cached by a hash of their configuration."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from navfail import labels
from navfail.checks import ConfigError
from navfail.data import cache
from navfail.data.table import FeatureTable, table_from_windows
from navfail.features import FeatureExtractor, add_range_feature_noise
from navfail.sim import Episodes, SimConfig, simulate
from navfail.windows import (
    WindowConfig,
    WindowSet,
    make_windows,
    sent_commands,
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
    return labels.severity_for(cfg, ep.min_distance, ep.path_deviation, ep.visible_distance)


def sim_windows(ep: Episodes, cfg: SimConfig, window: int, stride: int, horizon: int,
                command: bool = False, history: int = 0) -> WindowSet:
    """Labelled windows of simulated episodes, with the config's costs and scales (and,
    where asked, the command channels and a long history)."""
    return make_windows(ep, label_episodes(ep, cfg), window=window, stride=stride,
                        horizon=horizon, cost_ratio=cfg.labels.cost_ratio,
                        v_max=cfg.robot.v_max, max_range=cfg.sensors.max_range,
                        clearance=cfg.sensing == "paper",
                        commands=sent_commands(ep) if command else None, history=history)


def event_lengths(levels: np.ndarray, offsets: np.ndarray, level: int = labels.NEAR_MISS
                  ) -> np.ndarray:
    """Lengths (steps) of the runs of consecutive timesteps at ``level`` or worse,
    runs never crossing an episode boundary.

    >>> event_lengths(np.array([0, 2, 2, 0, 3, 2, 2]), np.array([0, 5, 7]))
    array([2, 1, 2])
    """
    hit = np.asarray(levels) >= level
    first = np.zeros(len(hit), dtype=bool)
    starts = np.asarray(offsets[:-1], dtype=np.int64)
    first[starts[starts < len(hit)]] = True
    start = hit & (first | ~np.concatenate([[False], hit[:-1]]))
    run_id = np.cumsum(start) * hit
    return np.bincount(run_id[hit])[1:] if hit.any() else np.zeros(0, dtype=np.int64)


def event_summary(lengths: np.ndarray, dt: float) -> dict:
    """Distribution of event lengths: count, mean, quantiles (steps) and mean seconds."""
    if len(lengths) == 0:
        return {"events": 0}
    q = np.percentile(lengths, [10, 25, 50, 75, 90])
    return {"events": len(lengths), "mean_steps": float(lengths.mean()),
            "mean_s": float(lengths.mean() * dt), "max_steps": int(lengths.max()),
            **{f"p{p}_steps": float(v) for p, v in zip((10, 25, 50, 75, 90), q, strict=True)}}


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
        "layouts": {"mode": cfg.layouts, "distinct": len(np.unique(ep.layout)),
                    "layout_seed": cfg.layout_seed},
        "sensing": cfg.sensing,
        "near_miss_events": event_summary(event_lengths(levels, ep.offsets), cfg.world.dt),
        "per_configuration": per_conf,
    }


def check_window_span(cfg: SimConfig, wcfg: WindowConfig, episodes: Episodes | None = None
                      ) -> None:
    """Refuse windows no episode can fill with their whole horizon: longer than an episode
    can be (before simulating), or than the longest simulated one (given ``episodes``)."""
    span = wcfg.window + wcfg.horizon
    if wcfg.history > cfg.world.max_steps:
        raise ConfigError(
            f"data.windows.history: {wcfg.history} steps exceeds data.world.max_steps = "
            f"{cfg.world.max_steps}, the longest an episode can be")
    if span > cfg.world.max_steps:
        raise ConfigError(
            f"data.windows: window + horizon = {wcfg.window} + {wcfg.horizon} = {span} "
            f"steps exceeds data.world.max_steps = {cfg.world.max_steps}, the longest "
            "an episode can be; no window would see its whole horizon")
    if episodes is not None:
        longest = int(episodes.lengths.max()) if episodes.n_episodes else 0
        if span > longest:
            raise ConfigError(
                f"data.windows: window + horizon = {span} steps exceeds the longest "
                f"simulated episode ({longest} steps of {episodes.n_episodes}); no window "
                "would see its whole horizon. Lower data.windows.window or "
                "data.windows.horizon")


def summarize_windows(ep: Episodes, cfg: SimConfig, wcfg: WindowConfig, seed: int) -> dict:
    """Window counts and shares before and after majority-class subsampling."""
    levels = label_episodes(ep, cfg)
    ws = make_windows(ep, levels, window=wcfg.window, stride=wcfg.stride,
                      horizon=wcfg.horizon, cost_ratio=cfg.labels.cost_ratio,
                      v_max=cfg.robot.v_max, max_range=cfg.sensors.max_range,
                      clearance=cfg.sensing == "paper")
    sub = ws.subset(subsample_normals(ws, wcfg.n_normal, seed))
    return {"config": {"window": wcfg.window, "stride": wcfg.stride, "horizon": wcfg.horizon,
                       "n_normal": wcfg.n_normal},
            "candidate": window_counts(ws), "subsampled": window_counts(sub),
            "near_miss_in_event_share": in_event_share(ws, levels)}


def in_event_share(ws: WindowSet, levels: np.ndarray) -> float:
    """Share of near-miss windows (worst level ahead = near-miss) whose last step is
    itself inside the event, the rest being precursors up to ``horizon`` steps ahead."""
    nm = ws.severity == labels.NEAR_MISS
    if not nm.any():
        return float("nan")
    return float((levels[ws.end_row[nm]] >= labels.NEAR_MISS).mean())


def feature_extractor_for(cfg: SimConfig, window: int = 10, command: bool = False,
                          history: int = 0) -> FeatureExtractor:
    """The feature extractor matching a simulator config (mission, dt, sensors), window
    length, command channels and history."""
    return FeatureExtractor.for_beams(cfg.world.start, cfg.world.goal, cfg.world.dt,
                                      cfg.sensors.max_range, cfg.sensors.angles_deg, window,
                                      cfg.sensing == "paper", command, history)


def build_sim_table(episodes: Episodes, cfg: SimConfig, *, window: int = 10,
                    stride: int = 3, horizon: int = 50, n_normal: int | None = 30_000,
                    feature_noise_sigma: float = 0.0, seed: int = 0,
                    protocol: str = "group_kfold", command: bool = False,
                    history: int = 0) -> FeatureTable:
    """Windows -> subsample -> features -> (optional) range-feature noise."""
    ws = sim_windows(episodes, cfg, window, stride, horizon, command, history)
    if len(ws) == 0:
        raise ConfigError(f"data.windows.window: no episode has {window} steps (longest "
                         f"{int(episodes.lengths.max()) if episodes.n_episodes else 0}); "
                         "lower the window or raise world.max_steps")
    return table_from_windows(
        ws, feature_extractor_for(cfg, window, command, history), n_normal=n_normal,
        seed=seed, layout=True,
        levels=cfg.labels.levels,
        transform=lambda f: add_range_feature_noise(f, feature_noise_sigma, seed),
        info={"protocol": protocol, "sensing": cfg.sensing,
              "layouts": {"mode": cfg.layouts,
                          "distinct": len(np.unique(episodes.layout)),
                          "layout_seed": cfg.layout_seed},
              "window": window, "stride": stride, "horizon": horizon,
              **({"history": history} if history else {}),
              "feature_noise_sigma": feature_noise_sigma,
              "data_fingerprint": cfg.fingerprint(seed),
              "beam_angles_deg": [float(a) for a in cfg.sensors.angles_deg]})
