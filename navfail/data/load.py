"""Build the :class:`~navfail.data.table.FeatureTable` a ``data/`` config describes."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from navfail.data.simulated import load_episodes
from navfail.data.table import FeatureTable, build_sim_table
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
        ep, _ = load_episodes(cfg, seed, cache_dir if data.get("cache", True) else None)
        return build_sim_table(ep, cfg, window=wcfg.window, stride=wcfg.stride,
                               horizon=wcfg.horizon, n_normal=wcfg.n_normal,
                               feature_noise_sigma=wcfg.feature_noise_sigma, seed=seed,
                               protocol=str(data.get("protocol", "group_kfold")))
    if kind == "uci":
        allowed = {"kind", "name", "path", "verify", "window", "horizon", "protocol", "gap"}
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise ValueError(f"data.{unknown[0]}: unknown field for kind uci; allowed: "
                             f"{', '.join(sorted(allowed))}")
        window, horizon = data.get("window", 10), data.get("horizon", 5)
        for name, v, low in (("window", window, 2), ("horizon", horizon, 1)):
            if isinstance(v, bool) or not isinstance(v, int) or v < low:
                raise ValueError(f"data.{name}: must be an integer >= {low}, got {v!r}")
        verify = data.get("verify", True)
        if not isinstance(verify, bool):
            raise ValueError(f"data.verify: must be true or false, got {verify!r}")
        return build_uci_table(data.get("path"), window=window, horizon=horizon,
                               verify=verify, protocol=str(data.get("protocol", "stratified")))
    raise ValueError(f"data.kind: unknown {kind!r}; allowed: {', '.join(KINDS)}")

