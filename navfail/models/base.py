"""The one estimator interface every experiment uses.

Every model (Lightning networks and tree baselines) follows scikit-learn's
convention, so experiments never branch on the model type::

    est.fit(X, y, sample_weight=w, cost=c, eval_set=(X_val, y_val, w_val, c_val))
    p = est.predict_proba(X_test)[:, 1]

``X`` is the standardised feature matrix ``(N, 21)`` or, for models whose
``input_kind`` is ``"raw"``, standardised raw windows ``(N, w, C)``.
"""

from __future__ import annotations

from typing import Any, ClassVar, Protocol, runtime_checkable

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
    """What navfail's scikit-learn estimators share: their inputs validated the way
    scikit-learn validates them (:meth:`_fit_inputs`, :meth:`_predict_input`), binary
    labels with :class:`~sklearn.preprocessing.LabelEncoder` semantics (``classes_`` the
    sorted labels, the second the failure class), ``predict_proba`` as two columns from
    the subclass's ``positive_proba`` and ``predict`` at the 0.5 threshold (or the
    estimator's ``threshold``). A subclass also inherits scikit-learn's ``BaseEstimator``
    and ``ClassifierMixin``; ``expected_failed_checks`` names the checks of
    :func:`sklearn.utils.estimator_checks.check_estimator` that cannot apply to the
    method, each with its reason.

    >>> from navfail.models import RandomForestEstimator
    >>> X = [[0.0], [1.0], [0.1], [0.9], [0.2], [0.8]]
    >>> y = ["clear", "failure", "clear", "failure", "clear", "failure"]
    >>> m = RandomForestEstimator(n_estimators=25).fit(X, y)
    >>> m.classes_.tolist(), m.predict([[0.95], [0.05]]).tolist()
    (['clear', 'failure'], ['failure', 'clear'])
    """

    #: Whether ``X`` may be raw windows ``(N, w, C)`` (the 1D-conv) besides features.
    _allow_nd = False
    #: The check names of scikit-learn's suite that cannot apply, with the reason.
    expected_failed_checks: ClassVar[dict[str, str]] = {}

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()  # type: ignore[misc]
        tags.classifier_tags.multi_class = False  # a failure ahead or not: two classes
        tags.input_tags.allow_nan = False  # NaN is refused, never scored (fail closed)
        tags.input_tags.sparse = False
        return tags

    def _fit_inputs(self, X: Any, y: Any, sample_weight: Any = None
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """``(X, y encoded as 0/1, sample weights or None)`` checked as scikit-learn checks
        them: finite, dense, non-empty numeric ``X``; a classification target of exactly
        two classes; weights of ``X``'s length, non-negative and not all zero. Sets
        ``n_features_in_`` and ``classes_``."""
        from sklearn.preprocessing import LabelEncoder
        from sklearn.utils.multiclass import check_classification_targets, type_of_target
        from sklearn.utils.validation import _check_sample_weight, validate_data

        X, y = validate_data(self, X, y, dtype=[np.float32, np.float64],
                             allow_nd=self._allow_nd, y_numeric=False)
        check_classification_targets(y)
        enc = LabelEncoder().fit(y)
        kind = type_of_target(y, input_name="y", raise_unknown=True)
        if kind != "binary" or len(enc.classes_) != 2:
            raise ValueError(
                f"Only binary classification is supported. The type of the target is "
                f"{kind}: y holds {len(enc.classes_)} class"
                f"{'' if len(enc.classes_) == 1 else 'es'} ({enc.classes_.tolist()[:10]}), "
                "and a navfail model needs exactly two (no failure ahead, failure ahead)")
        self.classes_ = enc.classes_
        if sample_weight is not None:
            sample_weight = _check_sample_weight(sample_weight, X, dtype=np.float64,
                                                 ensure_non_negative=True)
        return X, enc.transform(y).astype(np.int64), sample_weight

    def _predict_input(self, X: Any) -> np.ndarray:
        """``X`` for scoring: fitted first, then checked as at fit, with its width
        against ``n_features_in_``."""
        from sklearn.utils.validation import check_is_fitted, validate_data

        check_is_fitted(self)
        return validate_data(self, X, reset=False, dtype=[np.float32, np.float64],
                             allow_nd=self._allow_nd)

    def predict_proba(self, X: Any) -> np.ndarray:
        return two_columns(self.positive_proba(self._predict_input(X)))

    def predict(self, X: Any) -> np.ndarray:
        p = self.predict_proba(X)[:, 1]  # checks that the model is fitted
        threshold = float(getattr(self, "threshold", 0.5))
        return self.classes_[(p >= threshold).astype(np.int64)]

    def positive_proba(self, X: np.ndarray) -> np.ndarray:
        raise NotImplementedError
