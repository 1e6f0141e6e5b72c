"""``python -m study.closed_loop``: the closed-loop frontier of monitors, rules and an
oracle."""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from navfail.jobs import hydra_job
from study import configs_dir


@hydra_job("closed_loop", configs_dir)
def main(cfg: DictConfig) -> list:
    from study.closed_loop import closed_loop_experiment
    from study.report.closed_loop import markdown_table

    out = Path(cfg.paths.output_dir)
    rows = closed_loop_experiment(cfg, out)
    print(markdown_table([r for r in rows if r["pareto"]]))
    print(f"records (closed_loop.json), Pareto table and figure in {out}")
    return rows
