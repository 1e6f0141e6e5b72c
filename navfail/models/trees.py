"""Tree baselines with the paper's hyperparameters (section 4.1).

Both are scikit-learn estimators: the constructor stores its arguments, ``fit``
validates them, and ``get_params`` / ``set_params`` / :func:`sklearn.base.clone` see
every setting, the library settings passed through by keyword included.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.ensemble import RandomForestClassifier

from navfail.checks import ConfigError, check_int, check_number
from navfail.models.base import NavfailClassifier


class _ExtraParams(BaseEstimator):
    """``get_params`` / ``set_params`` over the named arguments and the library settings
    given by keyword, as XGBoost's own scikit-learn wrapper does. The keywords are kept
    in ``_extra`` (private: ``__init__`` sets no attribute but its parameters)."""

    @property
    def extra(self) -> dict[str, Any]:
        """The library settings given by keyword."""
        return self.__dict__.setdefault("_extra", {})

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        return super().get_params(deep) | dict(self.extra)

    def set_params(self, **params: Any) -> _ExtraParams:
        named = set(self._get_param_names())
        for k, v in params.items():
            if k in named:
                setattr(self, k, v)
            else:
                self.extra[k] = v
        return self


def _refuse_seed_twice(extra: dict[str, Any]) -> None:
    """The library's ``random_state`` is the run's seed; a second one is refused."""
    if "random_state" in extra:
        raise ConfigError("model.random_state: set from the run's seed; give seed=<n> "
                          "instead")


def _is_count(v: Any) -> bool:
    return isinstance(v, int | np.integer) and not isinstance(v, bool)


class RandomForestEstimator(NavfailClassifier, ClassifierMixin, _ExtraParams):
    """scikit-learn random forest (paper: 300 trees, depth 12); other keywords go to
    :class:`~sklearn.ensemble.RandomForestClassifier`. A whole ``max_samples`` is a cap on
    the windows each tree draws: a table with fewer draws all of them.

    >>> from sklearn.base import clone
    >>> clone(RandomForestEstimator(n_estimators=10, min_samples_leaf=3)).get_params()[
    ...     "min_samples_leaf"]
    3
    """

    input_kind = "features"
    expected_failed_checks: ClassVar[dict[str, str]] = {
        "check_sample_weight_equivalence_on_dense_data":
            "each tree draws a bootstrap sample: a weight of 2 is not the same draw as a "
            "repeated row (scikit-learn declares the same for RandomForestClassifier)",
        "check_classifiers_train":
            "a forest's probabilities are shares of trees, so a window can score exactly "
            "the threshold: predict then alerts (p >= threshold, the monitors' rule), where "
            "the argmax of predict_proba picks the first class; the check's other "
            "assertions pass for the estimators that share this code"}

    def __init__(self, n_estimators: int = 300, max_depth: int | None = 12, n_jobs: int = -1,
                 seed: int = 0, **extra: Any) -> None:
        self.n_estimators = n_estimators
        self.max_depth = max_depth
        self.n_jobs = n_jobs
        self.seed = seed
        self._extra = dict(extra)

    def validate(self) -> RandomForestEstimator:
        """Check every setting, naming it (also called by :meth:`fit`)."""
        check_int("model.n_estimators", self.n_estimators, low=1)
        if self.max_depth is not None:
            check_int("model.max_depth", self.max_depth, low=1)
        _refuse_seed_twice(self.extra)
        unknown = sorted(set(self.extra) - set(RandomForestClassifier().get_params()))
        if unknown:
            raise ConfigError(f"model.{unknown[0]}: unknown random-forest setting (see "
                              "sklearn.ensemble.RandomForestClassifier's parameters)")
        return self

    def fit(self, X: np.ndarray, y: np.ndarray, sample_weight: np.ndarray | None = None,
            **_: Any) -> RandomForestEstimator:
        self.validate()
        X, y, sample_weight = self._fit_inputs(X, y, sample_weight)
        extra = dict(self.extra)
        # a whole number of windows per tree is a cap: a smaller table bootstraps all of
        # its windows, as scikit-learn's default does
        if _is_count(extra.get("max_samples")) and extra["max_samples"] >= len(X):
            extra["max_samples"] = None
        self.model_ = RandomForestClassifier(**(
            dict(n_estimators=self.n_estimators, max_depth=self.max_depth, n_jobs=self.n_jobs,
                 random_state=self.seed) | extra))
        self.model_.fit(X, y, sample_weight=sample_weight)
        return self

    def positive_proba(self, X: np.ndarray) -> np.ndarray:
        return self.model_.predict_proba(X)[:, 1]

    @property
    def feature_importances_(self) -> np.ndarray:
        """The fitted library model's feature importances."""
        return self.model_.feature_importances_


class XGBoostEstimator(NavfailClassifier, ClassifierMixin, _ExtraParams):
    """XGBoost (paper: 300 trees, depth 6, learning rate 0.1); other keywords go to
    :class:`xgboost.XGBClassifier`.

    ``scale_pos_weight="balanced"`` is the paper's standard configuration under the
    class-balanced scheme: positive-class scaling ``n_neg / n_pos`` of the training
    labels instead of per-sample weights (``sample_weight`` is then not used). The run
    spec decides it, once, from the weighting scheme.
    """

    input_kind = "features"

    def __init__(self, n_estimators: int = 300, max_depth: int = 6, learning_rate: float = 0.1,
                 n_jobs: int = -1, seed: int = 0, scale_pos_weight: float | str | None = None,
                 **extra: Any) -> None:
        self.n_estimators = n_estimators
        self.max_depth = max_depth
        self.learning_rate = learning_rate
        self.n_jobs = n_jobs
        self.seed = seed
        self.scale_pos_weight = scale_pos_weight
        self._extra = dict(extra)

    def validate(self) -> XGBoostEstimator:
        """Check every setting, naming it (also called by :meth:`fit`)."""
        from xgboost import XGBClassifier

        check_int("model.n_estimators", self.n_estimators, low=1)
        check_int("model.max_depth", self.max_depth, low=1)
        check_number("model.learning_rate", self.learning_rate, 0.0, open_low=True)
        if self.scale_pos_weight not in (None, "balanced"):
            check_number("model.scale_pos_weight", self.scale_pos_weight, 0.0, open_low=True)
        _refuse_seed_twice(self.extra)
        # XGBoost passes unknown keywords to its booster and only warns at fit
        unknown = sorted(set(self.extra) - set(XGBClassifier().get_params()))
        if unknown:
            raise ConfigError(f"model.{unknown[0]}: unknown XGBoost setting (see "
                              "xgboost.XGBClassifier's parameters)")
        return self

    def fit(self, X: np.ndarray, y: np.ndarray, sample_weight: np.ndarray | None = None,
            **_: Any) -> XGBoostEstimator:
        from xgboost import XGBClassifier

        self.validate()
        X, y, sample_weight = self._fit_inputs(X, y, sample_weight)
        params = dict(n_estimators=self.n_estimators, max_depth=self.max_depth,
                      learning_rate=self.learning_rate, n_jobs=self.n_jobs,
                      random_state=self.seed, tree_method="hist",
                      eval_metric="logloss") | self.extra
        if self.scale_pos_weight == "balanced":
            n_pos = int(np.sum(y))
            params["scale_pos_weight"] = (len(y) - n_pos) / max(n_pos, 1)
            sample_weight = None
        elif self.scale_pos_weight is not None:
            params["scale_pos_weight"] = float(self.scale_pos_weight)
        self.model_ = XGBClassifier(**params)
        self.model_.fit(X, y, sample_weight=sample_weight)
        return self

    def positive_proba(self, X: np.ndarray) -> np.ndarray:
        return self.model_.predict_proba(X)[:, 1]

    @property
    def feature_importances_(self) -> np.ndarray:
        """The fitted library model's feature importances."""
        return self.model_.feature_importances_
