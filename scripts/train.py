"""Cross-validate a model under a weighting scheme; log, checkpoint, report.

    python scripts/train.py model=mlp weighting=adaptive
    python scripts/train.py model=lr weighting=fixed fold=2
    python scripts/train.py -m weighting=none,fixed,adaptive model=lr,mlp
    python scripts/train.py -m hydra/launcher=joblib model=lr,mlp       # parallel
"""

from __future__ import annotations

import hydra
from omegaconf import DictConfig

from navfail.cli import set_project_root

set_project_root(__file__)


@hydra.main(version_base="1.3", config_path="../configs", config_name="train")
def main(cfg: DictConfig) -> dict:
    from navfail.cli import run_validated
    from navfail.experiments.train import train

    return run_validated(lambda: train(cfg))


if __name__ == "__main__":
    main()
