"""The in-memory table every model learns from: windows, features, labels, context.

The shared format: it imports no data source.
:func:`navfail.data.simulated.build_sim_table` turns a simulated dataset into it
(windows, majority subsampling, the 21 features, the paper's optional
range-feature noise); :mod:`navfail.data.uci` builds the same table from the UCI
recording.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from navfail.features import FEATURE_NAMES


@dataclass
class FeatureTable:
    """N samples: features, raw windows, labels, costs, context and groups."""

    features: np.ndarray  # float32 (N, F)
    raw: np.ndarray  # float32 (N, w, C)
    target: np.ndarray  # int8 (N,)
    cost: np.ndarray  # float32 (N,)
    severity: np.ndarray  # int8 (N,)
    V: np.ndarray  # float32 (N,)
    U_raw: np.ndarray  # float32 (N,) unscaled; scale with training-fold statistics
    P: np.ndarray  # float32 (N,)
    group: np.ndarray  # int (N,) episode id (or time-block id)
    order: np.ndarray  # int64 (N,) position in time / record row (for blocked folds)
    layout: np.ndarray | None = None  # int (N,) obstacle-map id (layout_kfold), if any
    feature_names: tuple[str, ...] = FEATURE_NAMES
    info: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.target)

    def subset(self, idx: np.ndarray) -> FeatureTable:
        kw = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        for k in ("features", "raw", "target", "cost", "severity", "V", "U_raw", "P",
                  "group", "order", "layout"):
            if kw[k] is not None:
                kw[k] = kw[k][idx]
        return FeatureTable(**kw)
