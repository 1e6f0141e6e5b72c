"""``LightningDataModule`` over a :class:`~navfail.data.table.FeatureTable`.

One fold of the chosen protocol (episode-level ``GroupKFold`` by default). Within
the training partition it optionally carves out, by episode, a calibration set
(the nested protocol of section 4.4, 20 %) and a validation set for early
stopping (15 %). Standardisation of the features (and of the raw channels, for
the 1D-conv model) and the [0, 1] scaling of the uncertainty context ``U`` are
fitted on the fit partition only; the test fold is never seen by them.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import lightning as L
import numpy as np
import torch
from torch.utils.data import DataLoader

from navfail.checks import ConfigError, check_int
from navfail.data.datasets import (
    DEFAULT_BATCH_SIZE,
    WindowDataset,
    eval_loader,
    train_loader,
    trainer_processes,
)
from navfail.data.splits import fold_indices
from navfail.data.table import FeatureTable
from navfail.weighting import weight_fn_from_config
from navfail.windows import context_matrix, fit_uncertainty_range

log = logging.getLogger(__name__)

WeightFn = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


@dataclass
class Standardizer:
    """Per-column mean and std fitted on training data (std floored at 1e-8)."""

    mean: np.ndarray
    std: np.ndarray

    @classmethod
    def fit(cls, x: np.ndarray, axis: tuple[int, ...] = (0,)) -> Standardizer:
        x = np.asarray(x, dtype=np.float64)
        return cls(x.mean(axis=axis).astype(np.float32),
                   np.maximum(x.std(axis=axis), 1e-8).astype(np.float32))

    def transform(self, x: np.ndarray) -> np.ndarray:
        return ((np.asarray(x, dtype=np.float32) - self.mean) / self.std).astype(np.float32)


class NavDataModule(L.LightningDataModule):
    """Train / val / calibration / test loaders for one fold of a feature table."""

    def __init__(self, table: FeatureTable, fold: int = 0, *, n_folds: int = 5,
                 protocol: str | None = None, gap: int = 15, val_fraction: float = 0.15,
                 cal_fraction: float = 0.0, batch_size: int | None = DEFAULT_BATCH_SIZE,
                 weighting: str | Mapping[str, Any] | None = None,
                 weight_fn: WeightFn | None = None, seed: int = 0,
                 keys: tuple[str, ...] | None = None) -> None:
        super().__init__()
        self.table = table
        self.fold = fold
        self.n_folds = n_folds
        self.protocol = protocol
        self.gap = gap
        self.val_fraction = val_fraction
        self.cal_fraction = cal_fraction
        self.batch_size = None if batch_size is None else check_int("batch_size", batch_size,
                                                                     low=1)
        if weight_fn is None:
            if weighting is None:
                raise ConfigError("weighting: name the weighting scheme of the training "
                                  "samples (e.g. weighting='adaptive', a weighting config "
                                  "block, or 'none' for weight 1), or pass weight_fn")
            weight_fn = weight_fn_from_config({"scheme": weighting}
                                              if isinstance(weighting, str) else weighting)
        self.weight_fn = weight_fn
        #: the tensors the loaders serve (None: all; a model reads a few, e.g. features,
        #: target, weight and cost, and slicing the others per batch costs time)
        self.keys = None if keys is None else tuple(keys)
        self.seed = seed
        self.idx = fold_indices(table, fold, n_folds=n_folds, protocol=protocol, gap=gap,
                                val_fraction=val_fraction, cal_fraction=cal_fraction,
                                seed=seed)
        self._datasets: dict[str, WindowDataset] = {}
        self._views: dict[str, WindowDataset] = {}

    def setup(self, stage: str | None = None) -> None:
        if self._datasets:
            return
        t, fit = self.table, self.idx.fit
        self.feature_scaler = Standardizer.fit(t.features[fit])
        self.raw_scaler = Standardizer.fit(t.raw[fit], axis=(0, 1))
        self.u_range = fit_uncertainty_range(t.U_raw[fit])
        for name in ("fit", "val", "calibration", "test"):
            self._datasets[name] = self._dataset(name)

    def context(self, idx: np.ndarray) -> np.ndarray:
        """``(n, 3)`` context ``[V, U, P]`` with U scaled by the fit partition's range."""
        t = self.table
        return context_matrix(t.V[idx], t.U_raw[idx], t.P[idx], self.u_range)

    def _dataset(self, name: str) -> WindowDataset:
        """Fit and validation samples carry the scheme's weights (each normalised to
        unit mean over its own partition), so early stopping tracks the trained
        objective; calibration and test samples carry weight 1."""
        t = self.table
        idx = getattr(self.idx, name)
        ctx = self.context(idx)
        w = np.ones(len(idx))
        if name in ("fit", "val") and self.weight_fn is not None and len(idx):
            try:
                # a cost-ratio sweep reads the severity levels themselves
                levels = ({"severity": t.severity[idx]}
                          if getattr(self.weight_fn, "reads_severity", False) else {})
                w = self.weight_fn(t.cost[idx], ctx, t.target[idx], **levels)
            except ValueError:
                if name == "fit":
                    raise
                # e.g. class_balanced on validation episodes holding one class only
                log.warning("validation weights undefined for this fold; using 1")
        return WindowDataset(
            features=torch.from_numpy(self.feature_scaler.transform(t.features[idx])),
            raw=torch.from_numpy(self.raw_scaler.transform(t.raw[idx])),
            target=torch.from_numpy(t.target[idx].astype(np.float32)),
            cost=torch.from_numpy(t.cost[idx].astype(np.float32)),
            context=torch.from_numpy(ctx),
            weight=torch.from_numpy(np.asarray(w, dtype=np.float32)),
            group=torch.from_numpy(t.group[idx].astype(np.int64)),
        )

    def release(self) -> None:
        """Free the partitions' tensors (a later :meth:`dataset` builds them again). The
        fitted scalers stay. A Lightning trainer keeps its loaders, and so these
        datasets, in reference cycles that only the cyclic collector frees; emptying them
        here returns a finished fold's memory at once."""
        for ds in [*self._datasets.values(), *self._views.values()]:
            ds.tensors = {}
        self._datasets, self._views = {}, {}

    def dataset(self, name: str) -> WindowDataset:
        """The dataset of partition ``name``: fit, val, calibration or test."""
        self.setup()
        if name not in self._datasets:
            raise ConfigError(f"name: unknown partition {name!r}; allowed: "
                             f"{', '.join(self._datasets)}")
        return self._datasets[name]

    def _served(self, name: str) -> WindowDataset:
        ds = self.dataset(name)
        if self.keys is None:
            return ds
        if name not in self._views:  # the same tensors, fewer of them: no copy
            self._views[name] = WindowDataset(**{k: ds.tensors[k] for k in self.keys})
        return self._views[name]

    def train_dataloader(self) -> DataLoader:
        """Fit batches of ``batch_size``, shuffled by a seeded generator (one full batch,
        in order, when ``batch_size`` is None)."""
        return train_loader(self._served("fit"), self.batch_size, self.seed,
                            trainer_processes(self))

    def val_dataloader(self) -> DataLoader:
        return eval_loader(self._served("val"), self.batch_size, len(self.idx.fit))

    def test_dataloader(self) -> DataLoader:
        return eval_loader(self._served("test"), self.batch_size, len(self.idx.fit))

    def predict_dataloader(self) -> DataLoader:
        """The test fold, for ``trainer.predict``."""
        return self.test_dataloader()

    def calibration_dataloader(self) -> DataLoader:
        return eval_loader(self._served("calibration"), self.batch_size, len(self.idx.fit))
