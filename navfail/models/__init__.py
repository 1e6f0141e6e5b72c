"""Models behind one :class:`~navfail.models.base.Estimator` interface.

The estimators load on first use (``navfail.models.LightningEstimator`` imports
Lightning, the trees scikit-learn and XGBoost), so the networks and checkpoint
reading (:mod:`navfail.models.networks`, :mod:`navfail.models.checkpoints`) that an
exported monitor needs import with torch alone.
"""

from __future__ import annotations

import importlib
from typing import Any

from navfail.models.base import Estimator

_LAZY = {"LightningEstimator": "navfail.models.lightning",
         "LitClassifier": "navfail.models.lightning",
         "RandomForestEstimator": "navfail.models.trees",
         "RuleEstimator": "navfail.models.rules",
         "XGBoostEstimator": "navfail.models.trees"}

__all__ = ["Estimator", *_LAZY]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'navfail.models' has no attribute {name!r}")
