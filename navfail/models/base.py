"""The one estimator interface every experiment uses.

Every model (Lightning networks and tree baselines) follows scikit-learn's
convention, so experiments never branch on the model type::

    est.fit(X, y, sample_weight=w, cost=c, eval_set=(X_val, y_val, w_val, c_val))
    p = est.predict_proba(X_test)[:, 1]

``X`` is the standardised feature matrix ``(N, 21)`` or, for models whose
``input_kind`` is ``"raw"``, standardised raw windows ``(N, w, C)``.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Estimator(Protocol):
    """``fit(X, y, sample_weight=..., ...)`` and ``predict_proba(X) -> (N, 2)``."""

    input_kind: str

    def fit(self, X: np.ndarray, y: np.ndarray, sample_weight: np.ndarray | None = None,
            **kwargs: Any) -> Estimator: ...

    def predict_proba(self, X: np.ndarray) -> np.ndarray: ...


def two_columns(p: np.ndarray) -> np.ndarray:
    """``(N,)`` positive-class probabilities -> scikit-learn's ``(N, 2)``."""
    p = np.asarray(p, dtype=np.float64).reshape(-1)
    return np.stack([1.0 - p, p], axis=1)


class NavfailClassifier:
    """What navfail's scikit-learn estimators share: ``predict_proba`` as two columns from
    the subclass's ``positive_proba``, and ``predict`` at the 0.5 threshold (or the
    estimator's ``threshold``). A subclass also inherits scikit-learn's
    ``BaseEstimator`` and ``ClassifierMixin``."""

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        from sklearn.utils.validation import check_is_fitted

        check_is_fitted(self)
        return two_columns(self.positive_proba(X))

    def predict(self, X: np.ndarray) -> np.ndarray:
        threshold = float(getattr(self, "threshold", 0.5))
        return (self.predict_proba(X)[:, 1] >= threshold).astype(np.int64)

    def positive_proba(self, X: np.ndarray) -> np.ndarray:
        raise NotImplementedError
