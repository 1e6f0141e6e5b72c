"""Tree baselines with the paper's hyperparameters (section 4.1)."""

from __future__ import annotations

from typing import Any

import numpy as np
from sklearn.ensemble import RandomForestClassifier

from navfail.checks import ConfigError, check_int, check_number
from navfail.models.base import two_columns


class RandomForestEstimator:
    """scikit-learn random forest (paper: 300 trees, depth 12)."""

    input_kind = "features"

    def __init__(self, n_estimators: int = 300, max_depth: int | None = 12, n_jobs: int = -1,
                 seed: int = 0, **kwargs: Any) -> None:
        n_estimators = check_int("model.n_estimators", n_estimators, low=1)
        if max_depth is not None:
            max_depth = check_int("model.max_depth", max_depth, low=1)
        self.model = RandomForestClassifier(n_estimators=n_estimators, max_depth=max_depth,
                                            n_jobs=n_jobs, random_state=seed, **kwargs)

    def fit(self, X: np.ndarray, y: np.ndarray, sample_weight: np.ndarray | None = None,
            **_: Any) -> RandomForestEstimator:
        self.model.fit(X, y, sample_weight=sample_weight)
        return self

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        return two_columns(self.model.predict_proba(X)[:, 1])


class XGBoostEstimator:
    """XGBoost (paper: 300 trees, depth 6, learning rate 0.1).

    Under the class-balanced scheme the paper's standard configuration uses
    positive-class scaling for XGBoost: ``fit(..., scheme="class_balanced")``
    sets ``scale_pos_weight = n_neg / n_pos`` instead of per-sample weights.
    """

    input_kind = "features"

    def __init__(self, n_estimators: int = 300, max_depth: int = 6, learning_rate: float = 0.1,
                 n_jobs: int = -1, seed: int = 0, **kwargs: Any) -> None:
        n_estimators = check_int("model.n_estimators", n_estimators, low=1)
        max_depth = check_int("model.max_depth", max_depth, low=1)
        learning_rate = check_number("model.learning_rate", learning_rate, 0.0, open_low=True)
        from xgboost import XGBClassifier

        # XGBoost passes unknown keywords to its booster and only warns at fit
        unknown = sorted(set(kwargs) - set(XGBClassifier().get_params()))
        if unknown:
            raise ConfigError(f"model.{unknown[0]}: unknown XGBoost setting (see "
                              "xgboost.XGBClassifier's parameters)")
        self.params = dict(n_estimators=n_estimators, max_depth=max_depth,
                           learning_rate=learning_rate, n_jobs=n_jobs, random_state=seed,
                           tree_method="hist", eval_metric="logloss", **kwargs)
        self.model = None

    def fit(self, X: np.ndarray, y: np.ndarray, sample_weight: np.ndarray | None = None,
            scheme: str | None = None, **_: Any) -> XGBoostEstimator:
        from xgboost import XGBClassifier

        params = dict(self.params)
        if scheme == "class_balanced":
            n_pos = int(np.sum(y))
            params["scale_pos_weight"] = (len(y) - n_pos) / max(n_pos, 1)
            sample_weight = None
        self.model = XGBClassifier(**params)
        self.model.fit(X, y, sample_weight=sample_weight)
        return self

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        if self.model is None:
            raise RuntimeError("XGBoostEstimator: call fit before predict_proba")
        return two_columns(self.model.predict_proba(X)[:, 1])
