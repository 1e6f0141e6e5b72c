"""Replay a recorded log through an exported monitor, tick by tick.

    python scripts/replay.py monitor=checkpoints/.../best.monitor.pt log=runs.parquet
    python scripts/replay.py monitor=... log=my_bag/ bag.topics.odom=/robot/odom

Writes ``alerts.csv`` (episode, t, probability, alert, ready, the tick's label and
the monitor's target), ``replay.json`` and one figure per episode into the run
folder; ``docs/logs.md``.
"""

from __future__ import annotations

import hydra
from omegaconf import DictConfig, OmegaConf

from navfail.checks import ConfigError
from navfail.cli import set_project_root

set_project_root(__file__)


@hydra.main(version_base="1.3", config_path="../configs", config_name="replay")
def main(cfg: DictConfig) -> dict:
    from pathlib import Path

    from navfail.cli import run_validated
    from navfail.data import bags, logs
    from navfail.experiments.replay import ALERT_FIELDS, replay_log, summary
    from navfail.files import write_csv, write_json
    from navfail.monitor.module import load_script
    from navfail.report.figures import replay_episode

    def go() -> dict:
        if not cfg.monitor or not cfg.log:
            raise ConfigError("monitor, log: give the exported monitor and the log, e.g. "
                              "monitor=best.monitor.pt log=runs.parquet")
        if isinstance(cfg.max_figures, bool) or not isinstance(cfg.max_figures, int) or \
                cfg.max_figures < 0:
            raise ConfigError(f"max_figures: must be an integer >= 0, got {cfg.max_figures!r}")
        monitor = load_script(cfg.monitor)
        th = logs.LabelThresholds.from_dict(OmegaConf.to_container(cfg.labels), "labels")
        path = Path(cfg.log)
        is_log = path.suffix == ".parquet" or (path.is_dir() and any(path.glob("*.parquet")))
        log = logs.read_log(path) if is_log else bags.import_bags(
            path, bags.BagImport.from_dict(OmegaConf.to_container(cfg.bag, resolve=True)), th)
        rep = replay_log(monitor, log, th)
        out = Path(cfg.paths.output_dir)
        write_csv(out / "alerts.csv", rep.rows(), ALERT_FIELDS)
        result = {"monitor": str(cfg.monitor), "log": str(cfg.log), **summary(rep, log)}
        write_json(out / "replay.json", result)
        for k in range(min(log.n_episodes, cfg.max_figures)):
            rows, m = log.episode_rows(k), log.missions[k]
            name = str(log.ids[k]).replace("/", "_")
            replay_episode(log.columns["x"][rows], log.columns["y"][rows],
                           rep.probability[rows], rep.alert[rows], rep.severity[rows],
                           f"{log.ids[k]} ({Path(cfg.monitor).name})",
                           out / "figures" / f"{name}.png", start=m.start, goal=m.goal,
                           reference=m.path, threshold=float(monitor.threshold))
        o = result["overall"]
        print(f"{log.n_episodes} episode(s), {o['ticks']} ticks, {o['scored']} scored; alert "
              f"on {_pct(o['alert_share'])} of scored ticks, on {_pct(o['caught_share'])} of "
              f"those with a failure ahead, {_pct(o['false_alarm_share'])} of the others")
        print(f"alerts.csv and figures in {out}")
        return result

    return run_validated(go)


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.1f}%"


if __name__ == "__main__":
    main()
