"""``scripts/simulate.py``: simulate (or load from cache) a dataset and print its summary;
optionally also write it as an episode log and as a ROS bag."""

from __future__ import annotations

import time

from omegaconf import DictConfig

from navfail.checks import ConfigError, check_bool, check_int, check_path
from navfail.jobs import hydra_job
from navfail.jobs.groups import build


@hydra_job("simulate")
def main(cfg: DictConfig) -> dict:
    from navfail.data.simulated import (
        check_window_span,
        load_episodes,
        summarize,
        summarize_windows,
    )
    from navfail.files import write_json
    from navfail.report.text import format_dataset_summary, format_window_summary

    sim_cfg, win_cfg = build(cfg, "data", "data.windows")
    check_window_span(sim_cfg, win_cfg)
    seed = check_int("seed", cfg.seed, low=0)
    overwrite = check_bool("overwrite", cfg.overwrite)
    force = check_bool("force", cfg.force)
    if cfg.export and cfg.export_bag:
        _distinct(cfg.export, cfg.export_bag)
    if cfg.export:  # refuse a bad export target before simulating
        from navfail.data.logs import check_log_target

        check_log_target(check_path("export", cfg.export), overwrite, "export")
    if cfg.export_bag:
        from navfail.data.sim_recordings import check_bag_target

        check_bag_target(check_path("export_bag", cfg.export_bag), cfg.export_bag_storage,
                         "export_bag")
    t0 = time.perf_counter()
    cache_dir = cfg.paths.cache_dir if cfg.data.get("cache", True) else None
    if force and cache_dir is not None:
        from navfail.data.simulated import cache_path

        cache_path(sim_cfg, seed, cache_dir).unlink(missing_ok=True)
    episodes, hit = load_episodes(sim_cfg, seed, cache_dir)
    check_window_span(sim_cfg, win_cfg, episodes)
    summary = summarize(episodes, sim_cfg)
    summary.update(name=sim_cfg.name, seed=seed, from_cache=hit,
                   wall_time_s=time.perf_counter() - t0)
    summary["windows"] = summarize_windows(episodes, sim_cfg, win_cfg, seed)
    print(format_dataset_summary(summary))
    print(format_window_summary(summary["windows"], sim_cfg.name, summary["episodes"]))
    write_json(f"{cfg.paths.output_dir}/summary.json", summary)
    if cfg.export:
        from navfail.data.logs import write_log
        from navfail.data.sim_recordings import log_from_episodes

        out = write_log(cfg.export, log_from_episodes(episodes, sim_cfg), overwrite=overwrite)
        print(f"episode log written to {out} ({episodes.n_episodes} episodes, "
              f"{episodes.n_steps} ticks)")
    if cfg.export_bag:
        from navfail.data.sim_recordings import write_bag

        out = write_bag(episodes, sim_cfg, cfg.export_bag, cfg.export_bag_storage, seed=seed)
        print(f"bag written to {out} ({cfg.export_bag_storage}, {episodes.n_episodes} "
              "episodes)")
    return summary


def _distinct(log: object, bag: object) -> None:
    a, b = check_path("export", log).resolve(), check_path("export_bag", bag).resolve()
    if a == b or a in b.parents or b in a.parents:
        raise ConfigError(f"export_bag: {bag} must differ from export ({log}), and neither "
                          "may lie inside the other")
