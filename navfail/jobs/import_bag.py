"""``scripts/import_bag.py``: ROS bags into one episode log, with navfail's labels."""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from navfail.checks import ConfigError, check_bool, check_int, check_path
from navfail.jobs import hydra_job
from navfail.jobs.groups import build


@hydra_job("import_bag")
def main(cfg: DictConfig) -> str:
    from navfail.data.bags import import_bags, label_source, severity_counts
    from navfail.data.logs import check_log_target, write_log
    from navfail.files import write_json

    if not cfg.bags or not cfg.out:
        raise ConfigError("bags, out: give the bag(s) and the log to write, e.g. "
                          "bags=my_bag/ out=runs.parquet")
    check_path("bags", cfg.bags)
    overwrite = check_bool("overwrite", cfg.overwrite)
    workers = check_int("workers", cfg.workers, low=0) or _cores()
    out = check_log_target(check_path("out", cfg.out), overwrite)
    settings, th = build(cfg, "bag", "labels")
    print(label_source(settings), flush=True)
    log = import_bags(cfg.bags, settings, th, workers=workers)
    path = write_log(out, log, overwrite=overwrite)
    counts = severity_counts(log)
    summary = {"bags": str(cfg.bags), "out": str(path), "episodes": log.n_episodes,
               "ticks": log.n_ticks, "severity_ticks": counts, "columns": sorted(log.columns)}
    write_json(Path(cfg.paths.output_dir) / "import.json", summary)
    print(f"{log.n_episodes} episode(s), {log.n_ticks} ticks written to {path}")
    print("  ticks by label: " + ", ".join(f"{k} {v}" for k, v in counts.items()))
    return str(path)


def _cores() -> int:
    import os

    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (
        os.cpu_count() or 1)
