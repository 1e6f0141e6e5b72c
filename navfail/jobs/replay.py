"""``scripts/replay.py``: a recorded log through an exported monitor, tick by tick."""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from navfail.checks import ConfigError, check_int, check_path
from navfail.jobs import hydra_job
from navfail.jobs.groups import build


@hydra_job("replay")
def main(cfg: DictConfig) -> dict:
    from navfail.replay import replay_to_folder

    if not cfg.monitor or not cfg.log:
        raise ConfigError("monitor, log: give the exported monitor and the log, e.g. "
                          "monitor=best.monitor.pt log=runs.parquet")
    check_path("monitor", cfg.monitor)
    check_path("log", cfg.log)
    check_int("max_figures", cfg.max_figures, low=0)
    th, settings = build(cfg, "labels", "bag")
    out = Path(cfg.paths.output_dir)
    result = replay_to_folder(cfg.monitor, cfg.log, settings, th, out, cfg.max_figures)
    o = result["overall"]
    print(f"{result['episodes']} episode(s), {o['ticks']} ticks, {o['scored']} scored; "
          f"alert on {_pct(o['alert_share'])} of scored ticks, on "
          f"{_pct(o['caught_share'])} of those with a failure ahead, "
          f"{_pct(o['false_alarm_share'])} of the others")
    if result["unscored_episodes"]:
        print(f"  {result['unscored_episodes']} episode(s) shorter than the monitor's "
              f"window of {result['window']} ticks: none of their ticks was scored")
    print(f"alerts.csv and figures in {out}")
    return result


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.1f}%"
