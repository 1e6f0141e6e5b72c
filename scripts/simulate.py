"""Simulate (or load from cache) a navigation dataset and print its summary.

    python scripts/simulate.py data=sim
    python scripts/simulate.py data=sim_collision
    python scripts/simulate.py data.n_episodes=200 seed=3
    python scripts/simulate.py export=sim.parquet   # also as an episode log (docs/logs.md)
    python scripts/simulate.py export_bag=demo_bag  # also as a ROS 2 bag (MCAP)
"""

from __future__ import annotations

import time

import hydra
from omegaconf import DictConfig, OmegaConf

from navfail.checks import ConfigError, check_bool, check_path
from navfail.cli import run_validated, set_project_root
from navfail.files import write_json

set_project_root(__file__)


@hydra.main(version_base="1.3", config_path="../configs", config_name="simulate")
def main(cfg: DictConfig) -> dict:
    from navfail.data.simulated import (
        check_window_span,
        load_episodes,
        summarize,
        summarize_windows,
    )
    from navfail.report.text import format_dataset_summary, format_window_summary
    from navfail.sim import SimConfig
    from navfail.windows import WindowConfig

    data = OmegaConf.to_container(cfg.data, resolve=True)
    if data.get("kind", "sim") != "sim":
        run_validated(lambda: _not_simulated(data.get("kind")))
    sim_cfg = run_validated(lambda: SimConfig.from_dict(data))
    win_cfg = run_validated(lambda: WindowConfig.from_dict(data.get("windows")))
    run_validated(lambda: check_window_span(sim_cfg, win_cfg))
    seed = run_validated(lambda: _seed(cfg.seed))
    overwrite = run_validated(lambda: check_bool("overwrite", cfg.overwrite))
    force = run_validated(lambda: check_bool("force", cfg.force))
    if cfg.export and cfg.export_bag:
        run_validated(lambda: _distinct(cfg.export, cfg.export_bag))
    if cfg.export:  # refuse a bad export target before simulating
        from navfail.data.logs import check_log_target

        run_validated(lambda: check_log_target(check_path("export", cfg.export), overwrite,
                                               "export"))
    if cfg.export_bag:
        from navfail.data.sim_recordings import check_bag_target

        run_validated(lambda: check_bag_target(check_path("export_bag", cfg.export_bag),
                                               cfg.export_bag_storage,
                                               "export_bag"))
    t0 = time.perf_counter()
    cache_dir = cfg.paths.cache_dir if cfg.data.get("cache", True) else None
    if force and cache_dir is not None:
        from navfail.data.simulated import cache_path

        cache_path(sim_cfg, seed, cache_dir).unlink(missing_ok=True)
    episodes, hit = run_validated(lambda: load_episodes(sim_cfg, seed, cache_dir))
    run_validated(lambda: check_window_span(sim_cfg, win_cfg, episodes))
    summary = summarize(episodes, sim_cfg)
    summary.update(name=sim_cfg.name, seed=seed, from_cache=hit,
                   wall_time_s=time.perf_counter() - t0)
    summary["windows"] = run_validated(
        lambda: summarize_windows(episodes, sim_cfg, win_cfg, seed))
    print(format_dataset_summary(summary))
    print(format_window_summary(summary["windows"], sim_cfg.name, summary["episodes"]))
    write_json(f"{cfg.paths.output_dir}/summary.json", summary)
    if cfg.export:
        from navfail.data.logs import write_log
        from navfail.data.sim_recordings import log_from_episodes

        out = run_validated(lambda: write_log(cfg.export, log_from_episodes(episodes, sim_cfg),
                                              overwrite=overwrite))
        print(f"episode log written to {out} ({episodes.n_episodes} episodes, "
              f"{episodes.n_steps} ticks)")
    if cfg.export_bag:
        from navfail.data.sim_recordings import write_bag

        out = run_validated(lambda: write_bag(episodes, sim_cfg, cfg.export_bag,
                                              cfg.export_bag_storage, seed=seed))
        print(f"bag written to {out} ({cfg.export_bag_storage}, {episodes.n_episodes} "
              "episodes)")
    return summary


def _not_simulated(kind: object) -> None:
    raise ConfigError(f"data.kind: {kind!r} is recorded data, not simulated; choose "
                     "data=sim or data=sim_collision")


def _distinct(log: object, bag: object) -> None:
    a, b = check_path("export", log).resolve(), check_path("export_bag", bag).resolve()
    if a == b or a in b.parents or b in a.parents:
        raise ConfigError(f"export_bag: {bag} must differ from export ({log}), and neither "
                          "may lie inside the other")


def _seed(v: object) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        raise ConfigError(f"seed: must be an integer >= 0, got {v!r}")
    return v


if __name__ == "__main__":
    main()
