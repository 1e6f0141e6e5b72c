"""Cross-validated predictions, cached on disk by what produced them.

A :class:`~navfail.training.spec.RunSpec` names one cross-validation.
:func:`cv_predictions` runs it fold by fold and keeps, per fold, the test and
calibration indices and probabilities, the timings and (for tree models) the
feature importances, in a verified atomic cache (:mod:`navfail.data.cache`) keyed
by the hash of the whole spec and the table's content. Analyses that share a run
(the fixed-weight LR appears in six of them) compute it once, and an interrupted
reproduction resumes from the finished runs.
"""

from __future__ import annotations

import hashlib
import logging
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from navfail.data import cache
from navfail.data.table import FeatureTable
from navfail.metrics.evaluation import aggregate, evaluate
from navfail.training.spec import RunSpec

log = logging.getLogger(__name__)

@dataclass
class CVRun:
    """Per-fold predictions of one :class:`~navfail.training.spec.RunSpec` on one table."""

    spec: RunSpec
    folds: list[dict[str, np.ndarray]]
    seconds: list[dict[str, float]] = field(default_factory=list)

    def fold_metrics(self, table: FeatureTable, threshold: float = 0.5) -> list[dict]:
        return [evaluate(f["proba"], table.target[f["test_idx"]], table.cost[f["test_idx"]],
                         threshold, table.levels) for f in self.folds]

    def summary(self, table: FeatureTable, threshold: float = 0.5) -> dict[str, dict]:
        return aggregate(self.fold_metrics(table, threshold))

    def pooled(self) -> tuple[np.ndarray, np.ndarray]:
        """All test predictions (every sample once) and their indices into the table."""
        idx = np.concatenate([f["test_idx"] for f in self.folds])
        return np.concatenate([f["proba"] for f in self.folds]), idx


def table_digest(table: FeatureTable) -> str:
    """SHA-256 of the table's samples (features, raw windows, labels, context, groups),
    so a change anywhere upstream (simulator, windows, feature code) misses the cache."""
    if "content_sha256" not in table.info:
        h = hashlib.sha256()
        arrays = [table.features, table.raw, table.target, table.cost, table.V, table.U_raw,
                  table.P, table.group, table.order]
        if table.layout is not None:  # folds by map read it
            arrays.append(table.layout)
        for a in arrays:
            h.update(np.ascontiguousarray(a).view(np.uint8).reshape(-1).data)
        table.info["content_sha256"] = h.hexdigest()
    return table.info["content_sha256"]


def run_path(spec: RunSpec, table: FeatureTable, store: str | Path) -> Path:
    """Where the store keeps the cross-validation ``spec`` on ``table``."""
    key = spec.key(table_digest(table))
    return Path(store) / f"{spec.data}-{spec.model}-{spec.scheme}-{key}.npz"


def cv_predictions(spec: RunSpec, table: FeatureTable, *,
                   store: str | Path | None = None) -> CVRun:
    """Run (or load) the cross-validation ``spec`` on ``table``."""
    key = spec.key(table_digest(table))
    path = run_path(spec, table, store) if store else None

    def build() -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        factory = spec.estimator_factory()
        arrays: dict[str, np.ndarray] = {}
        seconds = []
        for k in range(spec.n_folds):
            res = spec.run_fold(table, k, factory)
            arrays[f"test_idx_{k}"] = res.test_idx.astype(np.int64)
            arrays[f"proba_{k}"] = res.proba.astype(np.float64)
            arrays[f"cal_idx_{k}"] = np.asarray(res.extra.get("cal_idx", []), dtype=np.int64)
            arrays[f"cal_proba_{k}"] = np.asarray(res.extra.get("cal_proba", []),
                                                  dtype=np.float64)
            imp = getattr(res.extra["estimator"], "feature_importances_", None)
            arrays[f"importance_{k}"] = np.asarray([] if imp is None else imp, dtype=np.float64)
            seconds.append({"fit": res.fit_seconds, "predict": res.predict_seconds,
                            "n_test": len(res.test_idx)})
            log.info("%s/%s/%s fold %d: fit %.1f s, HSR %.3f, FPR %.3f", spec.data,
                     spec.model, spec.scheme, k, res.fit_seconds, res.metrics["hsr"],
                     res.metrics["fpr"])
        return arrays, {"key": key, "spec": asdict(spec), "seconds": seconds}

    if path is None:
        arrays, meta = build()
    else:
        arrays, meta, _ = cache.load_or_build(path, build, expect_meta={"key": key})
    folds = [{name: arrays[f"{name}_{k}"] for name in
              ("test_idx", "proba", "cal_idx", "cal_proba", "importance")}
             for k in range(spec.n_folds)]
    return CVRun(spec, folds, meta["seconds"])
