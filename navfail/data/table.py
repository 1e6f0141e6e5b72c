"""The in-memory table every model learns from: windows, features, labels, context.

The shared format: it imports no data source. :func:`table_from_windows` is the one
pipeline from windows to the table (majority subsampling, the 21 features, an
optional feature transform), used by :func:`navfail.data.simulated.build_sim_table`
and :func:`navfail.data.logs.build_log_table`; :mod:`navfail.data.uci` builds the
same table from the UCI recording.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from navfail.checks import ConfigError
from navfail.features import FEATURE_NAMES, FeatureExtractor, extract_features
from navfail.labels import CostLevels
from navfail.windows import (
    WindowSet,
    channel_names,
    channel_units,
    subsample_normals,
    window_counts,
)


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
    #: the cost of each severity level that ``cost`` was made with: metrics, calibration
    #: and the weights' cost remapping read high severity and collision from here
    levels: CostLevels = field(default_factory=CostLevels)

    def __len__(self) -> int:
        return len(self.target)

    def subset(self, idx: np.ndarray) -> FeatureTable:
        kw = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        for k in ("features", "raw", "target", "cost", "severity", "V", "U_raw", "P",
                  "group", "order", "layout"):
            if kw[k] is not None:
                kw[k] = kw[k][idx]
        return FeatureTable(**kw)


def concatenate_tables(tables: Sequence[FeatureTable], info: dict[str, Any]
                       ) -> FeatureTable:
    """``tables`` as one, in order: each table's episode groups and time order renumbered
    past the earlier tables'; layout ids kept where every table has them; the first
    table's feature names and cost levels, and ``info``. Tables of other features,
    windows or cost levels are refused."""
    first = tables[0]
    for t in tables[1:]:
        if (t.feature_names != first.feature_names or t.raw.shape[1:] != first.raw.shape[1:]
                or t.levels != first.levels):
            raise ConfigError("tables: to join them they must share features, windows and "
                              "cost levels")
    cols = {k: [getattr(t, k) for t in tables] for k in ("features", "raw", "target", "cost",
                                                          "severity", "V", "U_raw", "P")}
    groups, orders, g0, o0 = [], [], 0, 0
    for t in tables:
        groups.append(t.group + g0)
        orders.append(t.order + o0)
        g0, o0 = int(groups[-1].max()) + 1, int(orders[-1].max()) + 1
    layout = (np.concatenate([t.layout for t in tables])
              if all(t.layout is not None for t in tables) else None)
    return dataclasses.replace(first, **{k: np.concatenate(v) for k, v in cols.items()},
                               group=np.concatenate(groups), order=np.concatenate(orders),
                               layout=layout, info=info)


def table_from_windows(ws: WindowSet, fx: FeatureExtractor, *, n_normal: int | None,
                       seed: int, info: dict[str, Any], levels: CostLevels,
                       transform: Callable[[np.ndarray], np.ndarray] | None = None,
                       layout: bool = False) -> FeatureTable:
    """Windows -> subsample the normals -> features -> the table: one pipeline for every
    source (the simulator and episode logs).

    ``levels`` are the costs the windows were labelled with; ``info`` is the source's
    own description (its beam angles included); the window
    counts before and after the subsampling, ``n_normal``, the extractor's config and
    the channel names and units are added here. ``transform`` edits the features (the
    simulator's optional range-feature noise); ``layout`` keeps each window's
    obstacle-map id.
    """
    counts_all = window_counts(ws)
    ws = ws.subset(subsample_normals(ws, n_normal, seed))
    feats = extract_features(ws.raw, fx)
    if transform is not None:
        feats = transform(feats)
    return FeatureTable(
        features=feats, raw=ws.raw, target=ws.target, cost=ws.cost, severity=ws.severity,
        V=ws.V, U_raw=ws.U_raw, P=ws.P, group=ws.episode, order=ws.end_row,
        layout=ws.layout if layout else None, levels=levels, feature_names=fx.names(),
        info={**info, "candidate_windows": counts_all, "windows": window_counts(ws),
              "n_normal": n_normal, "feature_config": fx.config(),
              "channels": list(channel_names(fx.n_sensors, fx.clearance, fx.command)),
              "channel_units": list(channel_units(fx.n_sensors, fx.clearance, fx.command))})
