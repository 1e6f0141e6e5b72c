"""Closed-loop frontier of monitors, rules and an oracle in the collision-inclusive simulator.

    python scripts/closed_loop.py
    python scripts/closed_loop.py policies=[stop_rotate] n_episodes=100
"""

from __future__ import annotations

import hydra
from omegaconf import DictConfig

from navfail.cli import set_project_root

set_project_root(__file__)


@hydra.main(version_base="1.3", config_path="../configs", config_name="closed_loop")
def main(cfg: DictConfig) -> list:
    from pathlib import Path

    from navfail.cli import run_validated
    from navfail.experiments.closed_loop import closed_loop_experiment
    from navfail.report.closed_loop import markdown_table

    out = Path(cfg.paths.output_dir)
    rows = run_validated(lambda: closed_loop_experiment(cfg, out))
    print(markdown_table([r for r in rows if r["pareto"]]))
    print(f"records (closed_loop.json), Pareto table and figure in {out}")
    return rows


if __name__ == "__main__":
    main()
