"""``python -m study.closed_loop``: the closed-loop frontier of monitors, rules and an
oracle."""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from navfail.jobs import hydra_job
from study import configs_dir


@hydra_job("closed_loop", configs_dir)
def main(cfg: DictConfig) -> list:
    from study.closed_loop.experiment import run_closed_loop
    from study.report.closed_loop import markdown_table, verdict_sentence, verdict_table

    out = Path(cfg.paths.output_dir)
    stored = run_closed_loop(cfg, out)
    rows = stored["records"]
    print(markdown_table([r for r in rows if r["pareto"]]))
    print(f"records (closed_loop.json), Pareto table, verdict and figure in {out}")
    print(verdict_table(stored["verdict"]).rsplit("\n\n", 1)[0])
    print(verdict_sentence(stored["verdict"]))  # the last line: what the loop concluded
    return rows
