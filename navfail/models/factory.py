"""Estimators from resolved ``model/`` config mappings (one place for every caller)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from hydra.utils import instantiate

from navfail.models.base import Estimator

LIGHTNING_TARGET = "navfail.models.LightningEstimator"


def is_lightning(model_cfg: dict[str, Any]) -> bool:
    """Whether the config builds a Lightning model (lr, mlp, conv1d: exportable)."""
    return model_cfg.get("_target_") == LIGHTNING_TARGET


def estimator_factory(model_cfg: dict[str, Any], seed: int = 0, threshold: float = 0.5,
                      trainer: dict[str, Any] | None = None
                      ) -> tuple[Callable[[], Estimator], float]:
    """``(factory, val_fraction)``.

    ``val_fraction`` (the share of training episodes the data module holds out for
    early stopping) is a data setting carried in the model config, so it is taken
    out here; ``trainer`` adds Lightning ``Trainer`` arguments (progress bar off by
    default).
    """
    cfg = dict(model_cfg)
    val_fraction = float(cfg.pop("val_fraction", 0.0))
    extra: dict[str, Any] = {"seed": seed}
    if is_lightning(cfg):
        extra |= {"threshold": threshold,
                  "trainer": {"enable_progress_bar": False, **(trainer or {})}}

    def factory() -> Estimator:
        return instantiate(cfg, _convert_="all", **extra)

    return factory, val_fraction
