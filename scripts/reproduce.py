"""Reproduce every table and figure of the paper beside the paper's numbers.

    python scripts/reproduce.py                        # all analyses, the paper's sizes
    python scripts/reproduce.py analysis=ablation      # one analysis
    python scripts/reproduce.py profile=quick          # small, end to end in minutes
    python scripts/reproduce.py -m analysis=models,uci,ablation hydra/launcher=joblib
    python scripts/reproduce.py analysis=report        # assemble the stored results
    python scripts/reproduce.py publish=true           # also write docs/REPRODUCTION.md
"""

from __future__ import annotations

import hydra
from omegaconf import DictConfig

from navfail.cli import set_project_root

set_project_root(__file__)


@hydra.main(version_base="1.3", config_path="../configs", config_name="reproduce")
def main(cfg: DictConfig) -> str:
    from navfail.cli import run_validated
    from navfail.experiments.reproduce import reproduce

    return str(run_validated(lambda: reproduce(cfg)))


if __name__ == "__main__":
    main()
