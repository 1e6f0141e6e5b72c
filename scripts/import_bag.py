"""Import ROS 1 / ROS 2 bags as an episode log (Parquet) navfail trains on.

    python scripts/import_bag.py bags=run1/ out=runs.parquet
    python scripts/import_bag.py bags=bags_folder/ out=runs.parquet bag.topics.cmd=/cmd_vel
    python scripts/import_bag.py bags=... out=... bag.topics.odom=/robot/odom \\
        bag.beam_angles_deg=[-60,-30,0,30,60]

No ROS installation is needed (the ``rosbags`` library reads the bags). Then
``python scripts/train.py data=logs data.path=runs.parquet``; ``docs/logs.md``.
"""

from __future__ import annotations

import hydra
from omegaconf import DictConfig, OmegaConf

from navfail.checks import ConfigError, check_bool, check_path
from navfail.cli import set_project_root

set_project_root(__file__)


@hydra.main(version_base="1.3", config_path="../configs", config_name="import_bag")
def main(cfg: DictConfig) -> str:
    from pathlib import Path

    from navfail.cli import run_validated
    from navfail.data.bags import BagImport, import_bags, severity_counts
    from navfail.data.logs import LabelThresholds, check_log_target, write_log
    from navfail.files import write_json

    def go() -> str:
        if not cfg.bags or not cfg.out:
            raise ConfigError("bags, out: give the bag(s) and the log to write, e.g. "
                              "bags=my_bag/ out=runs.parquet")
        check_path("bags", cfg.bags)
        overwrite = check_bool("overwrite", cfg.overwrite)
        out = check_log_target(check_path("out", cfg.out), overwrite)
        settings = BagImport.from_dict(OmegaConf.to_container(cfg.bag, resolve=True))
        th = LabelThresholds.from_dict(OmegaConf.to_container(cfg.labels, resolve=True),
                                       "labels")
        log = import_bags(cfg.bags, settings, th)
        path = write_log(out, log, overwrite=overwrite)
        counts = severity_counts(log)
        summary = {"bags": str(cfg.bags), "out": str(path), "episodes": log.n_episodes,
                   "ticks": log.n_ticks, "severity_ticks": counts,
                   "columns": sorted(log.columns)}
        write_json(Path(cfg.paths.output_dir) / "import.json", summary)
        print(f"{log.n_episodes} episode(s), {log.n_ticks} ticks written to {path}")
        print("  ticks by label: " + ", ".join(f"{k} {v}" for k, v in counts.items()))
        return str(path)

    return run_validated(go)


if __name__ == "__main__":
    main()
