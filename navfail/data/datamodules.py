"""``LightningDataModule`` over a :class:`~navfail.data.table.FeatureTable`.

One fold of the chosen protocol (episode-level ``GroupKFold`` by default). Within
the training partition it optionally carves out, by episode, a calibration set
(the nested protocol of section 4.4, 20 %) and a validation set for early
stopping (15 %). Standardisation of the features (and of the raw channels, for
the 1D-conv model) and the [0, 1] scaling of the uncertainty context ``U`` are
fitted on the fit partition only; the test fold is never seen by them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import lightning as L
import numpy as np
import torch

from navfail.data import splits
from navfail.data.datasets import WindowDataset, batch_loader
from navfail.data.table import FeatureTable
from navfail.windows import fit_uncertainty_range, scale_uncertainty

PROTOCOLS = ("group_kfold", "stratified", "blocked")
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


@dataclass
class FoldIndices:
    fit: np.ndarray
    val: np.ndarray
    calibration: np.ndarray
    test: np.ndarray


def fold_indices(table: FeatureTable, fold: int, *, n_folds: int = 5,
                 protocol: str = "group_kfold", gap: int = 15, val_fraction: float = 0.0,
                 cal_fraction: float = 0.0, seed: int = 0) -> FoldIndices:
    """Indices of one fold: fit / validation / calibration (inside training) and test."""
    if protocol not in PROTOCOLS:
        raise ValueError(f"protocol: unknown {protocol!r}; allowed: {', '.join(PROTOCOLS)}")
    if isinstance(fold, bool) or not isinstance(fold, int | np.integer) or not (
            0 <= fold < n_folds):
        raise ValueError(f"fold: must be an integer in [0, {n_folds}), got {fold!r}")
    if protocol == "group_kfold":
        folds = splits.group_kfold(table.group, n_folds)
    elif protocol == "stratified":
        folds = splits.stratified_kfold(table.target, n_folds, seed)
    else:
        order = np.argsort(table.order, kind="stable")
        folds = [(order[tr], order[te]) for tr, te in
                 splits.blocked_kfold(len(table), n_folds, gap)]
    train, test = folds[fold]
    if len(test) == 0 or len(train) == 0:
        raise ValueError(f"fold: fold {fold} has an empty training or test set")
    empty = np.zeros(0, dtype=np.int64)
    groups = table.group if protocol == "group_kfold" else _blocks(table, protocol)
    cal = val = empty
    fit = train
    if cal_fraction > 0:
        fit, cal = splits.split_by_group(fit, groups, cal_fraction, seed, "cal_fraction")
    if val_fraction > 0:
        fit, val = splits.split_by_group(fit, groups, val_fraction, seed + 1, "val_fraction")
    if table.target[fit].sum() == 0:
        raise ValueError(f"fold: fold {fold}'s training set has no positive sample")
    return FoldIndices(np.sort(fit), np.sort(val), np.sort(cal), np.sort(test))


def _blocks(table: FeatureTable, protocol: str) -> np.ndarray:
    """Pseudo-groups for one continuous recording: blocks of 100 consecutive samples."""
    rank = np.argsort(np.argsort(table.order, kind="stable"), kind="stable")
    return rank // 100


class NavDataModule(L.LightningDataModule):
    """Train / val / calibration / test loaders for one fold of a feature table."""

    def __init__(self, table: FeatureTable, fold: int = 0, *, n_folds: int = 5,
                 protocol: str = "group_kfold", gap: int = 15, val_fraction: float = 0.15,
                 cal_fraction: float = 0.0, batch_size: int = 4096,
                 weight_fn: WeightFn | None = None, seed: int = 0) -> None:
        super().__init__()
        self.table = table
        self.fold = fold
        self.n_folds = n_folds
        self.protocol = protocol
        self.gap = gap
        self.val_fraction = val_fraction
        self.cal_fraction = cal_fraction
        self.batch_size = batch_size
        self.weight_fn = weight_fn
        self.seed = seed
        self.idx = fold_indices(table, fold, n_folds=n_folds, protocol=protocol, gap=gap,
                                val_fraction=val_fraction, cal_fraction=cal_fraction,
                                seed=seed)
        self._datasets: dict[str, WindowDataset] = {}

    def setup(self, stage: str | None = None) -> None:
        if self._datasets:
            return
        t, fit = self.table, self.idx.fit
        self.feature_scaler = Standardizer.fit(t.features[fit])
        self.raw_scaler = Standardizer.fit(t.raw[fit], axis=(0, 1))
        self.u_range = fit_uncertainty_range(t.U_raw[fit])
        for name in ("fit", "val", "calibration", "test"):
            idx = getattr(self.idx, name)
            self._datasets[name] = self._dataset(idx, train=name == "fit")

    def context(self, idx: np.ndarray) -> np.ndarray:
        """``(n, 3)`` context ``[V, U, P]`` with U scaled by the fit partition's range."""
        t = self.table
        return np.stack([t.V[idx], scale_uncertainty(t.U_raw[idx], self.u_range), t.P[idx]],
                        axis=1).astype(np.float32)

    def _dataset(self, idx: np.ndarray, train: bool) -> WindowDataset:
        t = self.table
        ctx = self.context(idx)
        if train and self.weight_fn is not None:
            w = self.weight_fn(t.cost[idx], ctx, t.target[idx])
        else:
            w = np.ones(len(idx))
        return WindowDataset(
            features=torch.from_numpy(self.feature_scaler.transform(t.features[idx])),
            raw=torch.from_numpy(self.raw_scaler.transform(t.raw[idx])),
            target=torch.from_numpy(t.target[idx].astype(np.float32)),
            cost=torch.from_numpy(t.cost[idx].astype(np.float32)),
            context=torch.from_numpy(ctx),
            weight=torch.from_numpy(np.asarray(w, dtype=np.float32)),
            group=torch.from_numpy(t.group[idx].astype(np.int64)),
        )

    def dataset(self, name: str) -> WindowDataset:
        """The dataset of partition ``name``: fit, val, calibration or test."""
        self.setup()
        if name not in self._datasets:
            raise ValueError(f"name: unknown partition {name!r}; allowed: "
                             f"{', '.join(self._datasets)}")
        return self._datasets[name]

    def train_dataloader(self):
        return batch_loader(self.dataset("fit"), self.batch_size, shuffle=True, seed=self.seed)

    def val_dataloader(self):
        return batch_loader(self.dataset("val"), self.batch_size)

    def test_dataloader(self):
        return batch_loader(self.dataset("test"), self.batch_size)

    def calibration_dataloader(self):
        return batch_loader(self.dataset("calibration"), self.batch_size)
