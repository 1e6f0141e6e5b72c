"""Build the :class:`~navfail.data.table.FeatureTable` a ``data/`` config describes."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from navfail.checks import ConfigError
from navfail.data.simulated import build_sim_table, load_episodes
from navfail.data.table import FeatureTable
from navfail.data.uci import build_uci_table
from navfail.sim import SimConfig
from navfail.windows import WindowConfig

KINDS = ("sim", "uci")


def load_table(data: dict[str, Any], seed: int, cache_dir: str | Path | None
               ) -> FeatureTable:
    """Simulated (cached) or UCI feature table for a resolved ``data`` config mapping."""
    kind = data.get("kind", "sim")
    if kind == "sim":
        cfg = SimConfig.from_dict(data)
        wcfg = WindowConfig.from_dict(data.get("windows"))
        span = wcfg.window + wcfg.horizon
        if span > cfg.world.max_steps:  # no episode can be that long: refuse before work
            raise ConfigError(
                f"data.windows: window + horizon = {wcfg.window} + {wcfg.horizon} = {span} "
                f"steps exceeds data.world.max_steps = {cfg.world.max_steps}, the longest "
                "an episode can be; no window would see its whole horizon")
        ep, _ = load_episodes(cfg, seed, cache_dir if data.get("cache", True) else None)
        longest = int(ep.lengths.max()) if ep.n_episodes else 0
        if span > longest:
            raise ConfigError(
                f"data.windows: window + horizon = {span} steps exceeds the longest "
                f"simulated episode ({longest} steps of {ep.n_episodes}); no window would see "
                "its whole horizon. Lower data.windows.window or data.windows.horizon")
        return build_sim_table(ep, cfg, window=wcfg.window, stride=wcfg.stride,
                               horizon=wcfg.horizon, n_normal=wcfg.n_normal,
                               feature_noise_sigma=wcfg.feature_noise_sigma, seed=seed,
                               protocol=str(data.get("protocol", "group_kfold")))
    if kind == "uci":
        allowed = {"kind", "name", "path", "verify", "window", "horizon", "protocol", "gap"}
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise ConfigError(f"data.{unknown[0]}: unknown field for kind uci; allowed: "
                             f"{', '.join(sorted(allowed))}")
        window, horizon = data.get("window", 10), data.get("horizon", 5)
        for name, v, low in (("window", window, 2), ("horizon", horizon, 1)):
            if isinstance(v, bool) or not isinstance(v, int) or v < low:
                raise ConfigError(f"data.{name}: must be an integer >= {low}, got {v!r}")
        gap = data.get("gap", window + horizon)
        if isinstance(gap, bool) or not isinstance(gap, int) or gap < window + horizon:
            # a training window closer than w + h steps to the test block shares readings or
            # label steps with a test window (navfail.data.splits.blocked_kfold)
            raise ConfigError(f"data.gap: must be an integer >= window + horizon = "
                              f"{window} + {horizon} = {window + horizon}, got {gap!r}")
        verify = data.get("verify", True)
        if not isinstance(verify, bool):
            raise ConfigError(f"data.verify: must be true or false, got {verify!r}")
        return build_uci_table(data.get("path"), window=window, horizon=horizon,
                               verify=verify, protocol=str(data.get("protocol", "stratified")))
    raise ConfigError(f"data.kind: unknown {kind!r}; allowed: {', '.join(KINDS)}")

