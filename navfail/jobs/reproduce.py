"""``scripts/reproduce.py``: every table and figure of the paper, and what it lacks."""

from __future__ import annotations

from omegaconf import DictConfig

from navfail.jobs import hydra_job


@hydra_job("reproduce")
def main(cfg: DictConfig) -> str:
    from navfail.experiments.reproduce import reproduce

    return str(reproduce(cfg))
