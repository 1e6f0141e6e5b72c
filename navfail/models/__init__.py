"""Models behind one :class:`~navfail.models.base.Estimator` interface."""

from navfail.models.base import Estimator
from navfail.models.lightning import LightningEstimator, LitClassifier
from navfail.models.trees import RandomForestEstimator, XGBoostEstimator

__all__ = ["Estimator", "LightningEstimator", "LitClassifier", "RandomForestEstimator",
           "XGBoostEstimator"]
