"""``python -m study.closed_loop``: the closed-loop frontier of monitors, rules and an
oracle; ``--config-name closed_loop_families``: the hazard families
(:mod:`study.closed_loop.families`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from navfail.jobs import hydra_job
from study import configs_dir


@hydra_job("closed_loop", configs_dir)
def main(cfg: DictConfig) -> list:
    if cfg.task_name == "closed_loop_families":
        return families(cfg)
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


def families(cfg: DictConfig) -> list:
    """The hazard families: the experiment, then its verdict from the stored records."""
    from study.closed_loop.families import run_families
    from study.closed_loop.families_verdict import judge, verdict_lines

    out = Path(cfg.paths.output_dir)
    stored = run_families(cfg, out)
    with np.load(out / "families_episodes.npz") as z:
        verdict = judge(stored, dict(z))
    print("\n".join(verdict_lines(verdict)))
    print(f"records (families.json, families_episodes.npz) and examples in {out}")
    return verdict["rows"]
