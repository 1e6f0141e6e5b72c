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
                               feature_noise_sigma=wcfg.feature_noise_sigma, seed=seed)
    if kind == "uci":
        allowed = {"kind", "name", "path", "verify", "window", "horizon", "protocol", "gap"}
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise ValueError(f"data.{unknown[0]}: unknown field for kind uci; allowed: "
                             f"{', '.join(sorted(allowed))}")
        return build_uci_table(data.get("path"), window=int(data.get("window", 10)),
                               horizon=int(data.get("horizon", 5)),
                               verify=bool(data.get("verify", True)),
                               protocol=str(data.get("protocol", "stratified")))
    raise ValueError(f"data.kind: unknown {kind!r}; allowed: {', '.join(KINDS)}")
