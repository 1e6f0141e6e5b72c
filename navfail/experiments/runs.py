"""Cross-validated predictions, cached on disk by what produced them.

A :class:`CVSpec` names one cross-validation (data, model, weighting, cost
ratio for the weights, calibration share, protocol). :func:`cv_predictions`
runs it fold by fold and keeps, per fold, the test and calibration indices and
probabilities, the timings and (for tree models) the feature importances, in a
verified atomic cache (:mod:`navfail.data.cache`) keyed by a hash of the spec,
the resolved model config, the data fingerprint and the seed. Analyses that
share a run (the fixed-weight LR appears in six of them) compute it once, and
an interrupted reproduction resumes from the finished runs.
"""

from __future__ import annotations

import hashlib
import json
import logging
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from navfail.data import cache
from navfail.data.table import FeatureTable
from navfail.experiments.crossval import run_fold
from navfail.metrics.evaluation import aggregate, evaluate
from navfail.models.factory import estimator_factory

log = logging.getLogger(__name__)

STANDARD_COSTS = (1.0, 5.0, 25.0)


@dataclass(frozen=True)
class CVSpec:
    """One cross-validation: which data, model and weighting, and how it is split."""

    data: str
    model: str
    scheme: str
    params: tuple[tuple[str, float], ...] = ()
    cost_ratio: tuple[float, float, float] | None = None  # costs the weights see
    cal_fraction: float = 0.0
    protocol: str | None = None

    @staticmethod
    def of(data: str, model: str, scheme: str, params: dict[str, float] | None = None,
           **kw: Any) -> CVSpec:
        return CVSpec(data, model, scheme, tuple(sorted((params or {}).items())), **kw)


@dataclass
class CVRun:
    """Per-fold predictions of one :class:`CVSpec` on one table."""

    spec: CVSpec
    folds: list[dict[str, np.ndarray]]
    seconds: list[dict[str, float]] = field(default_factory=list)

    def fold_metrics(self, table: FeatureTable, threshold: float = 0.5) -> list[dict]:
        return [evaluate(f["proba"], table.target[f["test_idx"]], table.cost[f["test_idx"]],
                         threshold) for f in self.folds]

    def summary(self, table: FeatureTable, threshold: float = 0.5) -> dict[str, dict]:
        return aggregate(self.fold_metrics(table, threshold))

    def pooled(self) -> tuple[np.ndarray, np.ndarray]:
        """All test predictions (every sample once) and their indices into the table."""
        idx = np.concatenate([f["test_idx"] for f in self.folds])
        return np.concatenate([f["proba"] for f in self.folds]), idx


def cost_remap(ratio: tuple[float, float, float] | None
               ) -> Callable[[np.ndarray], np.ndarray] | None:
    """Map the label costs (1, 5, 25) to ``ratio``, for a cost-ratio sweep."""
    if ratio is None or tuple(float(r) for r in ratio) == STANDARD_COSTS:
        return None
    lut = dict(zip(STANDARD_COSTS, (float(r) for r in ratio), strict=True))

    def remap(c: np.ndarray) -> np.ndarray:
        out = np.zeros_like(c, dtype=np.float64)
        for src, dst in lut.items():
            out[np.isclose(c, src)] = dst
        return out

    return remap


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


def run_key(spec: CVSpec, model_cfg: dict, table: FeatureTable, seed: int,
            n_folds: int) -> str:
    """Hash of everything a run's predictions depend on, the protocol as resolved (the
    table's own when the spec leaves it open) and the blocked folds' gap included."""
    blob = json.dumps({"spec": asdict(spec), "model": model_cfg, "seed": seed,
                       "n_folds": n_folds, "data": table_digest(table), "v": 2,
                       "protocol": spec.protocol or table.info.get("protocol", "group_kfold"),
                       "gap": int(table.info.get("gap", 15))},
                      sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


def cv_predictions(spec: CVSpec, table: FeatureTable, model_cfg: dict, *, seed: int = 0,
                   n_folds: int = 5, store: str | Path | None = None) -> CVRun:
    """Run (or load) the cross-validation ``spec`` on ``table``."""
    key = run_key(spec, model_cfg, table, seed, n_folds)
    path = Path(store) / f"{spec.data}-{spec.model}-{spec.scheme}-{key}.npz" if store else None

    def build() -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        factory, vf = estimator_factory(model_cfg, seed)
        arrays: dict[str, np.ndarray] = {}
        seconds = []
        for k in range(n_folds):
            res = run_fold(table, k, factory, spec.scheme, dict(spec.params), n_folds=n_folds,
                           protocol=spec.protocol, gap=int(table.info.get("gap", 15)),
                           val_fraction=vf, seed=seed, cal_fraction=spec.cal_fraction,
                           cost_for_weights=cost_remap(spec.cost_ratio))
            arrays[f"test_idx_{k}"] = res.test_idx.astype(np.int64)
            arrays[f"proba_{k}"] = res.proba.astype(np.float64)
            arrays[f"cal_idx_{k}"] = np.asarray(res.extra.get("cal_idx", []), dtype=np.int64)
            arrays[f"cal_proba_{k}"] = np.asarray(res.extra.get("cal_proba", []),
                                                  dtype=np.float64)
            model = getattr(res.extra["estimator"], "model", None)
            imp = getattr(model, "feature_importances_", None)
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
             for k in range(n_folds)]
    return CVRun(spec, folds, meta["seconds"])
