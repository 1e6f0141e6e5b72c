"""``scripts/train.py``: k-fold cross-validation of one model x weighting."""

from __future__ import annotations

from omegaconf import DictConfig

from navfail.jobs import hydra_job
from navfail.jobs.groups import build


def run(cfg: DictConfig) -> dict:
    """The job on a composed ``train`` config: its weighting and calibration built from
    their groups, then :func:`navfail.training.train.train`."""
    from navfail.training.train import train

    weighting, calibration = build(cfg, "weighting", "calibration")
    return train(cfg, weighting, calibration)


@hydra_job("train")
def main(cfg: DictConfig) -> dict:
    return run(cfg)
