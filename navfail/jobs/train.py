"""``scripts/train.py``: k-fold cross-validation of one model x weighting."""

from __future__ import annotations

from omegaconf import DictConfig

from navfail.jobs import hydra_job


@hydra_job("train")
def main(cfg: DictConfig) -> dict:
    from navfail.training.train import train

    return train(cfg)
