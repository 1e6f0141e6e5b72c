"""Cross-validate an estimator under a weighting scheme, fold by fold."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from navfail.data.datamodules import NavDataModule
from navfail.data.datasets import DEFAULT_BATCH_SIZE
from navfail.data.table import FeatureTable
from navfail.metrics.evaluation import evaluate
from navfail.models.base import Estimator
from navfail.weighting import SchemeWeights


@dataclass
class FoldResult:
    fold: int
    metrics: dict[str, float]
    proba: np.ndarray
    target: np.ndarray
    cost: np.ndarray
    test_idx: np.ndarray
    fit_seconds: float
    predict_seconds: float
    extra: dict[str, Any] = field(default_factory=dict)


def run_fold(spec: Any, table: FeatureTable, fold: int, make_estimator: Callable[[], Estimator],
             level_costs: tuple[float, ...] | None = None,
             fit_kwargs: Callable[[NavDataModule], dict] | None = None) -> FoldResult:
    """Train on one fold's fit partition under ``spec`` (a
    :class:`~navfail.training.spec.RunSpec`: scheme and parameters, folds, protocol,
    gap, validation and calibration shares, threshold, seed), evaluate on its test fold.

    The calibration share of the training episodes is predicted into
    ``extra["cal_proba"]``, never trained on; ``level_costs`` are the costs the
    weighting scheme sees for severity levels 0-3 (a cost-ratio sweep, read off each
    window's level), while metrics keep the label costs. Call it as ``spec.run_fold(table, fold)``.
    """
    scheme, params, threshold = spec.scheme, dict(spec.params), spec.threshold
    est = make_estimator()
    dm = NavDataModule(table, fold, n_folds=spec.n_folds, protocol=spec.protocol, gap=spec.gap,
                       val_fraction=spec.val_fraction, cal_fraction=spec.cal_fraction,
                       seed=spec.seed,
                       batch_size=getattr(est, "batch_size", DEFAULT_BATCH_SIZE),
                       keys=(est.input_kind, "target", "weight", "cost"),
                       weight_fn=SchemeWeights(scheme, tuple(sorted(params.items())),
                                                level_costs))
    dm.setup()
    key = est.input_kind
    fit, test = dm.dataset("fit").tensors, dm.dataset("test").tensors
    kwargs: dict[str, Any] = dict(fit_kwargs(dm)) if fit_kwargs is not None else {}
    lightning = hasattr(est, "fit_datamodule")  # trainer.fit(module, datamodule=dm)
    t0 = time.perf_counter()
    if lightning:
        est.fit_datamodule(dm, **kwargs)
        t1 = time.perf_counter()
        proba = est.predict_proba(test[key])[:, 1]
    else:  # scikit-learn / XGBoost / the rules read arrays
        if getattr(est, "reads_feature_scaler", False):  # a rule: its quantities by name
            kwargs |= {"feature_names": table.feature_names,
                       "feature_mean": dm.feature_scaler.mean,
                       "feature_std": dm.feature_scaler.std}
        est.fit(fit[key].numpy(), fit["target"].numpy().astype(np.int64),
                sample_weight=fit["weight"].numpy(), cost=fit["cost"].numpy(),
                **kwargs)
        t1 = time.perf_counter()
        proba = est.predict_proba(test[key].numpy())[:, 1]
    t2 = time.perf_counter()
    y = test["target"].numpy().astype(np.int64)
    c = test["cost"].numpy().astype(np.float64)
    res = FoldResult(fold, evaluate(proba, y, c, threshold, table.levels), proba, y, c, dm.idx.test,
                     t1 - t0, t2 - t1, {"estimator": est, "datamodule": dm})
    res.metrics["latency_ms_per_sample"] = 1000.0 * (t2 - t1) / max(len(y), 1)
    if len(dm.idx.calibration):
        cal = dm.dataset("calibration").tensors[key]
        res.extra["cal_proba"] = est.predict_proba(
            cal if lightning else cal.numpy())[:, 1]
        res.extra["cal_idx"] = dm.idx.calibration
    dm.release()  # the fold's tensors: predicted, no longer needed (scalers are kept)
    return res
