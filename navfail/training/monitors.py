"""A fold's monitor: the one recipe from a trained fold to its record and its monitor.

:func:`fold_record` describes a fold (:class:`~navfail.monitor.meta.MonitorMeta`, from
the run's spec and the fold's data module, and the fold's scalers); training stores it
in the checkpoint, :func:`monitor_from_fold` assembles the monitor of a fold that was trained
in this process (the closed loop, the benchmarks), and :func:`save_tree_checkpoint`
writes a fitted tree ensemble's checkpoint (a tree estimator's ``fit`` writes nothing).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from navfail.data.datamodules import NavDataModule
from navfail.monitor.meta import FoldScalers, MonitorMeta
from navfail.monitor.module import Monitor
from navfail.training.crossval import FoldResult
from navfail.training.export import make_monitor
from navfail.training.spec import RunSpec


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
        window=max(int(info["window"]), int(info.get("history", 0))),  # input steps
        horizon=int(info["horizon"]),
        feature_names=dm.table.feature_names, feature_config=info.get("feature_config"),
        model=spec.model, arch=arch, weighting=spec.weighting, data=spec.data,
        data_fingerprint=info.get("data_fingerprint"), fold=dm.fold, seed=spec.seed,
        n_folds=spec.n_folds, protocol=spec.protocol, threshold=spec.threshold,
        sensing=info.get("sensing"), layouts=info.get("layouts"),
        beam_angles_deg=info.get("beam_angles_deg"), metrics=None, calibration=None,
        bag_import=info.get("bag_import"))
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


def save_tree_checkpoint(spec: RunSpec, res: FoldResult, folder: str | Path) -> str | None:
    """Write the fold's fitted tree ensemble with its record as ``folder/best.trees.onnx``
    and return its path; None, said on stderr and never in silence, where the onnx extra
    is missing."""
    from navfail.monitor.trees import SUFFIX, missing_onnx, write_tree_checkpoint

    if (why := missing_onnx()) is not None:
        print(f"tree checkpoint not written: {why}", file=sys.stderr)
        return None
    est, dm = res.extra["estimator"], res.extra["datamodule"]
    meta, scalers = fold_record(spec, dm)
    path = Path(folder) / f"best{SUFFIX}"
    return str(write_tree_checkpoint(path, est.model_, len(meta.feature_names),
                                     meta.to_dict() | {"scalers": scalers.to_dict()}))
