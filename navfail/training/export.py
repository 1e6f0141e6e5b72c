"""Export a trained Lightning checkpoint (or a rule's) as one TorchScript monitor file.

The file holds the feature extractor (the same torch code that built the
training data), the fold's scalers, the network and the decision threshold,
plus metadata (JSON, also readable as ``monitor.metadata``): channel order and
units, window length, horizon, weighting, data hash, the test metrics the fold
reached and the navfail version. It loads with ``torch.jit.load`` alone.

Tree models (rf, xgb) have no torch graph to script: their checkpoints
(``best.trees.onnx``) export as one ONNX monitor (:mod:`navfail.monitor.trees`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import torch

from navfail.checks import ConfigError, brief
from navfail.features import FeatureExtractor
from navfail.files import atomic_write_bytes
from navfail.models.checkpoints import read_checkpoint
from navfail.models.networks import MONITOR_ARCHS, build_net
from navfail.monitor.meta import FoldScalers, MonitorMeta, check_can_alert, monitor_info
from navfail.monitor.module import Monitor, save_script, script
from navfail.monitor.trees import check_widths


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Read a navfail Lightning checkpoint with ``weights_only=True`` and check it."""
    p = Path(path)
    ck = read_checkpoint(p, "ckpt")
    hp = ck.get("hyper_parameters") or {}
    if hp.get("arch") not in MONITOR_ARCHS:
        raise ConfigError(f"ckpt: {p} is not a navfail Lightning model or rule (arch "
                         f"{hp.get('arch')!r}); exportable: {', '.join(MONITOR_ARCHS)}; "
                         "tree models (rf, xgb) cannot be exported as TorchScript")
    return ck


def build_monitor(ck: dict[str, Any], threshold: float | None = None,
                  where: str = "the checkpoint") -> Monitor:
    """The (unscripted) monitor of a loaded checkpoint (``where``: its file, for errors)."""
    hp = ck["hyper_parameters"]
    record = ck.get("navfail") or {}
    meta = MonitorMeta.from_dict(record, f"ckpt: {where}")
    scalers = FoldScalers.from_dict(record.get("scalers"), f"ckpt: {where}")
    net = build_net(hp["arch"], n_features=hp["n_features"], n_channels=hp["n_channels"],
                    **(hp.get("net") or {}))
    state = {k[len("net."):]: v for k, v in (ck.get("state_dict") or {}).items()
             if k.startswith("net.")}
    broken = [k for k, v in state.items() if not bool(torch.isfinite(v).all())]
    if broken:
        raise ConfigError(f"ckpt: {where}: weights {brief(broken)} are not finite (NaN or "
                          "infinite: a diverged fit); such a monitor would alert on every "
                          "window. Train again, e.g. with a lower model.optimizer.lr")
    try:
        net.load_state_dict(state)
    except RuntimeError as e:
        def shapes(d: dict) -> str:
            return brief({k: list(v.shape) for k, v in d.items()}, 400)

        lines = str(e).splitlines()
        first = (lines[1] if len(lines) > 1 else lines[0]).strip().rstrip(".")
        raise ConfigError(
            f"ckpt: {where}: its weights do not fit the architecture it names (arch "
            f"{hp['arch']!r}, net {hp.get('net') or {}}, {hp['n_features']} features, "
            f"{hp['n_channels']} channels): {first}. The architecture expects "
            f"{shapes(net.state_dict())}; the weights are {shapes(state)}") from None
    if hp["arch"] != meta.arch:
        raise ConfigError(f"ckpt: {where}: its model is a {hp['arch']!r} network, its "
                          f"monitor record says {meta.arch!r}")
    if meta.feature_config is not None:  # a UCI fold is refused by make_monitor below
        check_widths(None if hp["arch"] == "conv1d" else int(hp["n_features"]), meta,
                     scalers, f"ckpt: {where}")
        if hp["arch"] == "conv1d" and meta.channels is not None and \
                int(hp["n_channels"]) != len(meta.channels):
            raise ConfigError(f"ckpt: {where}: its network reads {hp['n_channels']} "
                              f"channels, its record names {len(meta.channels)}: the "
                              "checkpoint and its record do not belong together")
    return make_monitor(net, meta, scalers, threshold, where)


def make_monitor(net: torch.nn.Module, meta: MonitorMeta, scalers: FoldScalers,
                 threshold: float | None = None, where: str = "the fold") -> Monitor:
    """Assemble a monitor from a trained network, its fold's record and scalers; a
    ``threshold`` given here replaces the record's (and its calibration)."""
    if meta.feature_config is None or meta.channels is None:
        raise ConfigError(f"ckpt: {where} has no feature configuration (trained on UCI); "
                          "only models of simulated data or episode logs can be exported")
    extractor = FeatureExtractor(**meta.feature_config)
    if threshold is not None:
        # how the threshold was chosen (conformal risk control: alpha, loss, calibration
        # size, bound) no longer applies
        meta = meta.replace(threshold=float(threshold),
                            calibration={"method": "set at export",
                                         "threshold": float(threshold)})
    m = Monitor(extractor, net, meta.arch == "conv1d",
                torch.tensor(scalers.feature_mean), torch.tensor(scalers.feature_std),
                torch.tensor(scalers.raw_mean), torch.tensor(scalers.raw_std),
                float(meta.threshold), meta.window, json.dumps(monitor_info(meta),
                                                               sort_keys=True))
    return m.eval()


SUFFIX = {"torchscript": ".monitor.pt", "onnx": ".monitor.onnx", "export": ".monitor.pt2"}


def default_format(ckpt: str | Path) -> str:
    """The format a checkpoint exports to when none is named: ONNX for a tree ensemble
    (its only format), TorchScript for a network or a rule."""
    from navfail.monitor.trees import is_tree_checkpoint

    return "onnx" if is_tree_checkpoint(ckpt) else "torchscript"


def export_monitor(ckpt: str | Path, out: str | Path, threshold: float | None = None,
                   fmt: str | None = None, overwrite: bool = False,
                   allow_silent: bool = False) -> Path:
    """Save the checkpoint's monitor atomically to ``out`` as TorchScript (``.pt``), ONNX
    (``.onnx``) or a ``torch.export`` program (``.pt2``); see :mod:`navfail.monitor.formats`.
    ``fmt`` None: :func:`default_format`. A monitor that can never alert is refused
    unless ``allow_silent`` (:func:`check_can_alert`).

    ``out`` may not be the checkpoint itself, and an existing ``out`` is replaced only
    with ``overwrite=True`` (then atomically)."""
    fmt = default_format(ckpt) if fmt is None else fmt
    if fmt not in SUFFIX:
        raise ConfigError(f"format: unknown {fmt!r}; allowed: {', '.join(SUFFIX)}")
    out = Path(out)
    if out.resolve() == Path(ckpt).resolve():
        raise ConfigError(f"out: {out} is the checkpoint being exported (ckpt); choose "
                          "another file")
    if out.exists() and not overwrite:
        raise ConfigError(f"out: {out} exists; pass overwrite=true to replace it")
    from navfail.monitor.trees import export_tree_monitor, is_tree_checkpoint

    if is_tree_checkpoint(ckpt):
        if fmt != "onnx":
            raise ConfigError(f"format: a tree checkpoint ({ckpt}) exports as onnx only (one "
                              f"graph of the features and the ensemble); got {fmt!r}")
        return export_tree_monitor(ckpt, out, threshold, overwrite, allow_silent)
    monitor = build_monitor(load_checkpoint(ckpt), threshold, str(ckpt))
    check_can_alert(float(monitor.threshold), str(ckpt), allow_silent)
    if fmt != "torchscript":
        from navfail.monitor import formats

        save = formats.export_onnx if fmt == "onnx" else formats.export_program
        return save(monitor, out, overwrite=overwrite)
    scripted = script(monitor)
    return atomic_write_bytes(out, lambda buf: save_script(scripted, buf,
                                                           {"navfail.json": monitor.metadata}),
                              overwrite=overwrite)
