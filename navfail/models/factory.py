"""Estimators from resolved ``model/`` config mappings (one place for every caller)."""

from __future__ import annotations

import re
import sys
from collections.abc import Callable
from typing import Any

from hydra.errors import InstantiationException
from hydra.utils import instantiate

from navfail.checks import ConfigError
from navfail.models.base import Estimator

LIGHTNING_TARGET = "navfail.models.LightningEstimator"
XGBOOST_TARGET = "navfail.models.XGBoostEstimator"
RULE_TARGET = "navfail.models.RuleEstimator"
#: The tree ensembles: no torch graph, a tree checkpoint (navfail.monitor.trees)
TREE_TARGETS = ("navfail.models.XGBoostEstimator", "navfail.models.RandomForestEstimator")

#: The only callables a config may name in ``_target_``: a config is code, and Hydra's
#: ``instantiate`` would call anything importable (``torch.load``, ``os.system``).
ALLOWED_TARGETS = (
    LIGHTNING_TARGET, "navfail.models.RandomForestEstimator",
    XGBOOST_TARGET, RULE_TARGET,
    *(f"torch.optim.{o}" for o in ("Adam", "AdamW", "SGD", "LBFGS", "RMSprop", "Adagrad",
                                   "NAdam", "RAdam")),
    *(f"torch.optim.lr_scheduler.{s}" for s in ("StepLR", "CosineAnnealingLR",
                                                "ReduceLROnPlateau", "ExponentialLR")),
)


def check_targets(cfg: Any, where: str = "model") -> None:
    """Refuse any ``_target_`` in ``cfg`` (nested) that is not in :data:`ALLOWED_TARGETS`."""
    if isinstance(cfg, dict):
        t = cfg.get("_target_")
        if t is not None and t not in ALLOWED_TARGETS:
            raise ConfigError(f"{where}._target_: {t!r} is not allowed (configs are code; "
                              f"navfail instantiates only {', '.join(ALLOWED_TARGETS)})")
        for k, v in cfg.items():
            check_targets(v, f"{where}.{k}")
    elif isinstance(cfg, list | tuple):
        for i, v in enumerate(cfg):
            check_targets(v, f"{where}[{i}]")


def is_lightning(model_cfg: dict[str, Any]) -> bool:
    """Whether the config builds a Lightning model (lr, mlp, conv1d: exportable)."""
    return model_cfg.get("_target_") == LIGHTNING_TARGET


def is_rule(model_cfg: dict[str, Any]) -> bool:
    """Whether the config builds a hand rule (``model=rule_*``: nothing to train)."""
    return model_cfg.get("_target_") == RULE_TARGET


def exports_monitor(model_cfg: dict[str, Any]) -> bool:
    """Whether the config's model becomes a monitor (a Lightning network or a rule)."""
    return is_lightning(model_cfg) or is_rule(model_cfg)


def for_scheme(model_cfg: dict[str, Any], scheme: str | None) -> dict[str, Any]:
    """The model settings a weighting scheme implies, decided here once: under
    ``class_balanced`` XGBoost uses positive-class scaling (the paper's standard
    configuration, ``scale_pos_weight = n_neg / n_pos``) instead of per-sample weights."""
    cfg = dict(model_cfg)
    if (scheme == "class_balanced" and cfg.get("_target_") == XGBOOST_TARGET
            and cfg.get("scale_pos_weight") is None):
        cfg["scale_pos_weight"] = "balanced"
    return cfg


def estimator_factory(model_cfg: dict[str, Any], seed: int = 0, threshold: float = 0.5,
                      trainer: dict[str, Any] | None = None, scheme: str | None = None
                      ) -> Callable[[], Estimator]:
    """A factory of fresh estimators, every setting checked now; ``trainer`` adds
    Lightning ``Trainer`` arguments (progress bar off by default), ``scheme`` the
    settings the weighting scheme implies (:func:`for_scheme`)."""
    check_targets(model_cfg)
    cfg = for_scheme(model_cfg, scheme)
    extra: dict[str, Any] = {"seed": seed}
    if is_lightning(cfg):
        tr = {"enable_progress_bar": False, **(trainer or {})}
        if tr["enable_progress_bar"] is None:  # a bar on a terminal; in a log, \r floods it
            tr["enable_progress_bar"] = sys.stdout.isatty()
        extra |= {"threshold": threshold, "trainer": tr}
    elif is_rule(cfg):
        extra["threshold"] = threshold

    def factory() -> Estimator:
        try:
            return instantiate(cfg, _convert_="all", **extra)
        except InstantiationException as e:  # Hydra wraps our own setting errors
            if isinstance(e.__cause__, ConfigError):
                raise e.__cause__ from None
            unknown = re.search(r"unexpected keyword argument '(\w+)'", str(e.__cause__))
            if isinstance(e.__cause__, TypeError) and unknown:
                raise ConfigError(f"model.{unknown.group(1)}: unknown setting of "
                                  f"{cfg.get('_target_')}") from None
            raise

    factory().validate()  # every setting checked now, before any data; fit checks again
    return factory
