"""Build the :class:`~navfail.data.table.FeatureTable` a ``data/`` config describes."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from navfail.checks import (
    ConfigError,
    check_bool,
    check_choice,
    check_int,
    check_number,
    reject_unknown,
)
from navfail.data.simulated import build_sim_table, check_window_span, load_episodes
from navfail.data.table import FeatureTable
from navfail.data.uci import build_uci_table
from navfail.sim import SimConfig
from navfail.windows import WindowConfig

KINDS = ("sim", "uci", "logs")
#: Share of the training episodes held out as validation episodes (for the models that
#: use them: Lightning models unless ``use_validation: false``), unless
#: ``data.val_fraction`` says.
DEFAULT_VAL_FRACTION = 0.15


def load_table(data: dict[str, Any], seed: int, cache_dir: str | Path | None
               ) -> FeatureTable:
    """Simulated (cached), UCI or episode-log feature table for a resolved ``data``
    config mapping; ``table.info`` carries the split settings (``val_fraction``, and
    ``gap`` for UCI) that :class:`~navfail.training.spec.RunSpec` resolves."""
    data = dict(data)
    val = check_number("data.val_fraction", data.pop("val_fraction", DEFAULT_VAL_FRACTION),
                       0.0, 1.0, open_high=True)
    table = _load(data, seed, cache_dir)
    table.info["val_fraction"] = val
    return table


def _load(data: dict[str, Any], seed: int, cache_dir: str | Path | None) -> FeatureTable:
    kind = data.get("kind", "sim")
    if kind == "sim":
        cfg = SimConfig.from_dict(data)
        wcfg = WindowConfig.from_dict(data.get("windows"))
        check_window_span(cfg, wcfg)  # no episode can be that long: refuse before work
        ep, _ = load_episodes(cfg, seed, cache_dir if data.get("cache", True) else None)
        check_window_span(cfg, wcfg, ep)
        return build_sim_table(ep, cfg, window=wcfg.window, stride=wcfg.stride,
                               horizon=wcfg.horizon, n_normal=wcfg.n_normal,
                               feature_noise_sigma=wcfg.feature_noise_sigma, seed=seed,
                               protocol=str(data.get("protocol", "group_kfold")),
                               command=wcfg.command, history=wcfg.history)
    if kind == "uci":
        reject_unknown("data", data, ("kind", "name", "path", "verify", "window", "horizon",
                                      "protocol", "gap"))
        window, horizon = data.get("window", 10), data.get("horizon", 5)
        for name, v, low in (("window", window, 2), ("horizon", horizon, 1)):
            check_int(f"data.{name}", v, low=low)
        gap = data.get("gap", window + horizon)
        if isinstance(gap, bool) or not isinstance(gap, int) or gap < window + horizon:
            # a training window closer than w + h steps to the test block shares readings or
            # label steps with a test window (navfail.data.splits.blocked_kfold)
            raise ConfigError(f"data.gap: must be an integer >= window + horizon = "
                              f"{window} + {horizon} = {window + horizon}, got {gap!r}")
        verify = check_bool("data.verify", data.get("verify", True))
        table = build_uci_table(data.get("path"), window=window, horizon=horizon,
                                verify=verify, protocol=str(data.get("protocol", "stratified")))
        table.info["gap"] = gap  # the blocked folds' (navfail.training.spec.RunSpec)
        return table
    if kind == "logs":
        return _log_table(data, seed)
    raise ConfigError(f"data.kind: unknown {kind!r}; allowed: {', '.join(KINDS)}")


def _log_table(data: dict[str, Any], seed: int) -> FeatureTable:
    from navfail.data import logs

    reject_unknown("data", data, ("kind", "name", "path", "clearance_channel", "v_max",
                                  "protocol", "labels", "windows", "cache"))
    if not data.get("path"):
        raise ConfigError("data.path: required for data=logs (a .parquet episode log or a "
                          "folder of them; docs/logs.md)")
    wcfg = WindowConfig.from_dict(data.get("windows"))
    if wcfg.feature_noise_sigma:
        raise ConfigError("data.windows.feature_noise_sigma: the paper's offline feature "
                          "noise is for simulated data; must be 0 for logs")
    protocol = check_choice("data.protocol", data.get("protocol", "group_kfold"),
                            ("group_kfold",))
    cc = data.get("clearance_channel")
    check_bool("data.clearance_channel", cc, allow_none=True)
    v_max = data.get("v_max")
    if v_max is not None:
        check_number("data.v_max", v_max, 0.0, open_low=True)
    log = logs.read_log(data["path"])
    return logs.build_log_table(
        log, window=wcfg.window, stride=wcfg.stride, horizon=wcfg.horizon,
        n_normal=wcfg.n_normal, seed=seed,
        thresholds=logs.Labels.from_dict(data.get("labels")),
        clearance_channel=cc, v_max=v_max, protocol=protocol, command=wcfg.command,
        history=wcfg.history)

