"""A fold's monitor: the one recipe from a trained fold to its record and its monitor.

:func:`fold_record` describes a fold (:class:`~navfail.monitor.meta.MonitorMeta`, from
the run's spec and the fold's data module, and the fold's scalers); training stores it
in the checkpoint, and :func:`monitor_from_fold` assembles the monitor of a fold that
was trained in this process (the closed loop, the benchmarks).
"""

from __future__ import annotations

import numpy as np

from navfail.data.datamodules import NavDataModule
from navfail.experiments.crossval import FoldResult
from navfail.experiments.spec import RunSpec
from navfail.monitor.export import make_monitor
from navfail.monitor.meta import FoldScalers, MonitorMeta
from navfail.monitor.module import Monitor


def fold_record(spec: RunSpec, dm: NavDataModule) -> tuple[MonitorMeta, FoldScalers]:
    """The monitor record and the scalers of ``dm``'s fold under ``spec`` (what a
    checkpoint needs to be evaluated or exported alone). A table without monitor
    channels (the UCI recording) leaves channels, features and sensing ``None``: its
    folds are not exportable."""
    info = dm.table.info
    # a Lightning network or a rule names its arch; a tree model is its name (xgb, rf)
    arch = spec.model_config.get("arch") or spec.model
    meta = MonitorMeta(
        channels=info.get("channels"), channel_units=info.get("channel_units"),
        window=int(info["window"]), horizon=int(info["horizon"]),
        feature_names=dm.table.feature_names, feature_config=info.get("feature_config"),
        model=spec.model, arch=arch, weighting=spec.weighting, data=spec.data,
        data_fingerprint=info.get("data_fingerprint"), fold=dm.fold, seed=spec.seed,
        n_folds=spec.n_folds, protocol=spec.protocol, threshold=spec.threshold,
        sensing=info.get("sensing"), layouts=info.get("layouts"),
        beam_angles_deg=info.get("beam_angles_deg"), metrics=None, calibration=None)
    scalers = FoldScalers(
        feature_mean=dm.feature_scaler.mean.tolist(),
        feature_std=dm.feature_scaler.std.tolist(),
        raw_mean=np.asarray(dm.raw_scaler.mean).reshape(-1).tolist(),
        raw_std=np.asarray(dm.raw_scaler.std).reshape(-1).tolist(),
        u_range=tuple(dm.u_range))
    return meta, scalers


def monitor_from_fold(spec: RunSpec, res: FoldResult) -> Monitor:
    """The (unscripted) monitor of a fold trained in this process, at the spec's
    threshold, with the fold's test metrics in its record."""
    est, dm = res.extra["estimator"], res.extra["datamodule"]
    meta, scalers = fold_record(spec, dm)
    return make_monitor(est.monitor_net, meta.replace(metrics=dict(res.metrics)), scalers)
