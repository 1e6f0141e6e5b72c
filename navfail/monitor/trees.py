"""Tree-ensemble monitors (XGBoost, random forest): one ONNX graph from raw windows to an
alert, as the neural monitors' ONNX files.

A tree model's checkpoint is its ensemble as an ONNX graph (features in, probabilities
out; converted by onnxmltools for XGBoost and skl2onnx for scikit-learn's forest) with the
fold's monitor record in the graph's metadata (``navfail.checkpoint``): data, never a
pickle. :func:`export_tree_monitor` composes the monitor from it: the input rules as a
fail-safe flag and the very feature extractor of the neural monitors, exported from
torch (:class:`TreeFront`), then the fold's scaler, then the ensemble, then the
fail-safe probability (a window the rules refuse, or a probability that is not a
number, scores 1.0) and the alert at the threshold. Inputs, outputs and metadata are
those of :mod:`navfail.monitor.formats`: ``raw (B, w, C)`` in, ``probability (B,)`` and
``alert (B,)`` out, ``navfail.json`` in the metadata.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor, nn

from navfail.checks import ConfigError
from navfail.features import FeatureExtractor
from navfail.files import atomic_write_bytes
from navfail.monitor.inputs import command_cap, flag_tensor
from navfail.monitor.meta import FoldScalers, MonitorMeta, check_can_alert, monitor_info

#: The tree models a monitor can hold.
TREE_ARCHS = ("xgb", "rf")
#: The metadata key of a tree checkpoint's monitor record.
RECORD_KEY = "navfail.checkpoint"
SUFFIX = ".trees.onnx"
OPSET = 18


def missing_onnx() -> str | None:
    """Why tree monitors cannot be built here (a package of the onnx extra is missing),
    or None."""
    import importlib.util

    for name in ("onnx", "onnxscript", "onnxmltools", "skl2onnx"):
        if importlib.util.find_spec(name) is None:
            return f"tree monitors need the onnx extra ({name} is missing): pip install " \
                   "'navfail[onnx]'"
    return None


def _need_onnx() -> None:
    if (why := missing_onnx()) is not None:
        raise ConfigError(why)


def ensemble_onnx(model: Any, n_features: int) -> Any:
    """The fitted library model (``xgboost.XGBClassifier`` or scikit-learn's
    ``RandomForestClassifier``) as an ONNX graph ``features (B, n) -> probabilities
    (B, 2)``."""
    _need_onnx()
    if type(model).__module__.startswith("xgboost"):
        from onnxmltools import convert_xgboost
        from onnxmltools.convert.common.data_types import FloatTensorType

        m = convert_xgboost(model, initial_types=[("features",
                                                   FloatTensorType([None, n_features]))],
                            target_opset=15)  # the converter's newest
    else:  # scikit-learn compares float32 features with float64 thresholds: so does
        # the graph (a float32 threshold would move some splits by one rounding)
        from skl2onnx import convert_sklearn
        from skl2onnx.common.data_types import DoubleTensorType

        m = convert_sklearn(model, initial_types=[("features",
                                                   DoubleTensorType([None, n_features]))],
                            target_opset={"": OPSET, "ai.onnx.ml": 3},
                            options={id(model): {"zipmap": False}})
    # the ensemble is ai.onnx.ml operators only: state the default opset of the monitor
    domains = {op.domain for op in m.opset_import}
    for op in m.opset_import:
        if op.domain in ("", "ai.onnx"):
            op.version = OPSET
    if "" not in domains and "ai.onnx" not in domains:
        m.opset_import.add(domain="", version=OPSET)
    return m


def _load_onnx(p: Path, field: str, what: str) -> Any:
    """The ONNX model at ``p``; a missing, truncated or foreign file is an error naming
    ``field`` and the file."""
    _need_onnx()
    import onnx

    if not p.is_file():
        raise ConfigError(f"{field}: no such file {p}")
    try:
        return onnx.load(str(p))
    except Exception as e:  # a truncated or foreign file: protobuf's own error types
        raise ConfigError(f"{field}: {p} is not a readable {what} "
                          f"({type(e).__name__})") from None


def write_tree_checkpoint(path: str | Path, model: Any, n_features: int, record: dict
                          ) -> Path:
    """Save a fitted ensemble and its fold's monitor record (``MonitorMeta`` fields and
    ``scalers``) as a tree checkpoint, atomically."""
    import onnx

    m = ensemble_onnx(model, n_features)
    entry = m.metadata_props.add()
    entry.key, entry.value = RECORD_KEY, json.dumps(record, sort_keys=True)
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write_bytes(p, lambda buf: onnx.save(m, buf))


def read_tree_checkpoint(path: str | Path) -> tuple[Any, dict]:
    """``(ensemble graph, record)`` of a tree checkpoint; anything else is refused."""
    p = Path(path)
    m = _load_onnx(p, "ckpt", "ONNX tree checkpoint")
    meta = {e.key: e.value for e in m.metadata_props}
    if RECORD_KEY not in meta:
        raise ConfigError(f"ckpt: {p} is an ONNX file but not a navfail tree checkpoint (no "
                          f"{RECORD_KEY!r} metadata); train one with scripts/train.py "
                          "model=xgb (or rf)")
    return m, json.loads(meta[RECORD_KEY])


def set_record(path: str | Path, record: dict) -> None:
    """Replace a tree checkpoint's record (the fold's metrics, a calibrated threshold),
    atomically."""
    import onnx

    m, _ = read_tree_checkpoint(path)
    for e in m.metadata_props:
        if e.key == RECORD_KEY:
            e.value = json.dumps(record, sort_keys=True)
    atomic_write_bytes(Path(path), lambda buf: onnx.save(m, buf))


class TreeFront(nn.Module):
    """Raw windows -> the fold's standardised features and the fail-safe flag (a window
    the input rules refuse): the front of a tree monitor, exported from torch."""

    def __init__(self, extractor: FeatureExtractor, feature_mean: Tensor,
                 feature_std: Tensor, max_range: float, n_channels: int) -> None:
        super().__init__()
        self.extractor = copy.deepcopy(extractor)
        self.extractor.sort_median = True  # nanmedian has no ONNX form; same values
        # (x - mean) / std, the very float32 operations that standardised the training
        # features (a fused x * scale + shift rounds differently, and a tree's split is a
        # step: one rounding can move a window across it)
        self.register_buffer("mean", feature_mean.to(torch.float32).reshape(-1))
        self.register_buffer("std", feature_std.to(torch.float32).reshape(-1))
        self.max_range = float(max_range)
        self.n_command = 2 if extractor.command else 0
        self.register_buffer("cap", command_cap(n_channels, self.max_range, self.n_command))

    def forward(self, raw: Tensor) -> tuple[Tensor, Tensor]:
        clean, broken = flag_tensor(raw.to(torch.float32), self.cap, self.max_range,
                                    n_command=self.n_command)
        z = (self.extractor(clean) - self.mean) / self.std
        # a refused window's features may be anything: zeros keep the trees finite
        z = torch.where(broken.unsqueeze(1), torch.zeros_like(z), z)
        return z, broken


def _front_onnx(front: TreeFront, window: int, n_channels: int) -> Any:
    from navfail.monitor.formats import onnx_model

    example = torch.full((2, window, n_channels), 1.0)
    return onnx_model(front.eval(), example, ["features", "broken"], OPSET)


def compose(front: Any, trees: Any, threshold: float, metadata: str) -> Any:
    """One graph: ``raw -> front -> ensemble -> fail-safe probability, alert``."""
    import onnx
    from onnx import TensorProto, compose, helper

    trees = compose.add_prefix(trees, "trees/")
    trees.ir_version = front.ir_version
    wanted = trees.graph.input[0].type.tensor_type.elem_type  # float, or double (forest)
    front = copy.deepcopy(front)
    front.graph.node.append(helper.make_node("Cast", ["features"], ["features_in"],
                                             to=wanted))
    front.graph.output.append(helper.make_tensor_value_info("features_in", wanted,
                                                            ["batch", None]))
    merged = compose.merge_models(front, trees, io_map=[("features_in", "trees/features")],
                                  outputs=["broken", "trees/probabilities"])
    g = merged.graph
    g.initializer.extend([
        helper.make_tensor("tail/one_index", TensorProto.INT64, [], [1]),
        helper.make_tensor("tail/one", TensorProto.FLOAT, [], [1.0]),
        helper.make_tensor("tail/threshold", TensorProto.FLOAT, [], [float(threshold)])])
    g.node.extend([
        helper.make_node("Gather", ["trees/probabilities", "tail/one_index"], ["tail/p_any"],
                         axis=1),
        helper.make_node("Cast", ["tail/p_any"], ["tail/p"], to=TensorProto.FLOAT),
        helper.make_node("IsNaN", ["tail/p"], ["tail/nan"]),
        helper.make_node("Or", ["tail/nan", "broken"], ["tail/bad"]),
        helper.make_node("Where", ["tail/bad", "tail/one", "tail/p"], ["probability"]),
        helper.make_node("GreaterOrEqual", ["probability", "tail/threshold"], ["alert"])])
    del g.output[:]
    g.output.extend([helper.make_tensor_value_info("probability", TensorProto.FLOAT, ["batch"]),
                     helper.make_tensor_value_info("alert", TensorProto.BOOL, ["batch"])])
    del merged.metadata_props[:]
    entry = merged.metadata_props.add()
    entry.key, entry.value = "navfail.json", metadata
    onnx.checker.check_model(merged)
    return merged


def _input_width(graph: Any) -> int | None:
    """The feature count an ensemble graph reads (its input's second dimension)."""
    dims = graph.graph.input[0].type.tensor_type.shape.dim
    return int(dims[1].dim_value) if len(dims) == 2 and dims[1].dim_value > 0 else None


def check_widths(width: int | None, meta: MonitorMeta, scalers: FoldScalers,
                 where: str) -> None:
    """The ensemble's input width, the record's feature names, the scaler and the
    feature extractor its configuration builds must agree: a monitor whose trees read
    other features than it computes would score every window wrongly, without a word."""
    sizes = {"the record's feature_names": len(meta.feature_names),
             "the scaler's feature_mean": len(scalers.feature_mean),
             "the scaler's feature_std": len(scalers.feature_std)}
    if meta.feature_config is not None:
        sizes["the extractor of feature_config"] = \
            FeatureExtractor(**meta.feature_config).n_features
    if width is not None:
        sizes["the ensemble's input"] = width
    if len(set(sizes.values())) > 1:
        raise ConfigError(f"{where}: its parts disagree on the number of features ("
                          + ", ".join(f"{k} {v}" for k, v in sizes.items())
                          + "): the checkpoint and its record do not belong together; "
                          "train and export it again")


def is_tree_checkpoint(path: str | Path) -> bool:
    return str(path).endswith(SUFFIX)


def export_tree_monitor(ckpt: str | Path, out: str | Path, threshold: float | None = None,
                        overwrite: bool = False, allow_silent: bool = False) -> Path:
    """The tree checkpoint ``ckpt`` as an ONNX monitor at ``out`` (atomically); a
    ``threshold`` given here replaces the record's. A monitor that can never alert is
    refused unless ``allow_silent`` (:func:`~navfail.monitor.meta.check_can_alert`)."""
    import onnx

    trees, record = read_tree_checkpoint(ckpt)
    meta = MonitorMeta.from_dict(record, f"ckpt: {ckpt}")
    scalers = FoldScalers.from_dict(record.get("scalers"), f"ckpt: {ckpt}")
    if meta.feature_config is None or meta.channels is None:
        raise ConfigError(f"ckpt: {ckpt} has no feature configuration (trained on UCI); "
                          "only models of simulated data or episode logs can be exported")
    if threshold is not None:
        meta = meta.replace(threshold=float(threshold),
                            calibration={"method": "set at export",
                                         "threshold": float(threshold)})
    check_widths(_input_width(trees), meta, scalers, f"ckpt: {ckpt}")
    check_can_alert(float(meta.threshold), str(ckpt), allow_silent)
    fx = FeatureExtractor(**meta.feature_config)
    n_channels = len(meta.channels)
    front = TreeFront(fx, torch.tensor(scalers.feature_mean), torch.tensor(scalers.feature_std),
                      float(fx.max_range), n_channels)
    # the scalers travel in the metadata too: a streaming monitor scores the ensemble on
    # its incremental features (TreeScorer)
    info = monitor_info(meta) | {"scalers": scalers.to_dict()}
    model = compose(_front_onnx(front, meta.window, n_channels), trees, meta.threshold,
                    json.dumps(info, sort_keys=True))
    return atomic_write_bytes(Path(out), lambda buf: onnx.save(model, buf),
                              overwrite=overwrite)


class TreeScorer:
    """The ensemble of a tree monitor file, on one window's features at a time: the
    fold's scaler (the training's float32 operations), then the file's own ensemble,
    walked by one compiled call (:mod:`navfail.monitor.tree_walk`), or in ONNX Runtime
    where the walk does not read it (``compiled`` False) or a feature is not a number.
    For :class:`~navfail.monitor.streaming.StreamingMonitor`."""

    def __init__(self, model: Any, scalers: FoldScalers) -> None:
        import onnxruntime as ort
        from onnx.shape_inference import infer_shapes
        from onnx.utils import Extractor

        from navfail.monitor.tree_walk import compile_ensemble

        # the ensemble reads "features_in" (the front's features, cast to its input type)
        sub = Extractor(infer_shapes(model)).extract_model(["features_in"],
                                                           ["trees/probabilities"])
        opts = ort.SessionOptions()  # one window at a time: one thread, no pool to wake
        opts.intra_op_num_threads = opts.inter_op_num_threads = 1
        self.session = ort.InferenceSession(sub.SerializeToString(), opts,
                                            providers=["CPUExecutionProvider"])
        if (width := _input_width(sub)) is not None and width != len(scalers.feature_mean):
            raise ConfigError(f"monitor: its ensemble reads {width} features, its scaler "
                              f"has {len(scalers.feature_mean)}: the file's parts do not "
                              "belong together; export it again")
        elem = sub.graph.input[0].type.tensor_type.elem_type
        self.dtype = np.float64 if elem == 11 else np.float32  # 11: TensorProto.DOUBLE
        self.mean = np.asarray(scalers.feature_mean, np.float32)
        self.std = np.asarray(scalers.feature_std, np.float32)
        self.scale = np.stack([self.mean, self.std])
        self.walk = compile_ensemble(sub, self.session)

    @property
    def compiled(self) -> bool:
        """Whether the compiled walk scores the ensemble."""
        return self.walk is not None

    def __call__(self, features: list[float] | np.ndarray) -> float:
        if self.walk is not None:
            p = self.walk(np.asarray(features, np.float64), self.scale)
            if p == p:
                return p
        return self.library(features)

    def library(self, features: list[float] | np.ndarray) -> float:
        """The same probability from ONNX Runtime."""
        z = (np.asarray(features, np.float32) - self.mean) / self.std
        p = self.session.run(["trees/probabilities"],
                             {"features_in": z.astype(self.dtype)[None]})[0]
        return float(p[0, 1])


def load_tree_monitor(path: str | Path) -> tuple[Any, dict]:
    """``(model, metadata)`` of a tree monitor file; a neural ONNX monitor or any other
    file is refused, saying what to use instead."""
    p = Path(path)
    model = _load_onnx(p, "monitor", "ONNX file")
    meta = {e.key: e.value for e in model.metadata_props}
    if "navfail.json" not in meta:
        raise ConfigError(f"monitor: {p} is not a navfail monitor (no navfail.json metadata)")
    info = json.loads(meta["navfail.json"])
    if info.get("arch") not in TREE_ARCHS:
        raise ConfigError(f"monitor: {p} is a neural ONNX monitor ({info.get('arch')!r}); "
                          "stream its TorchScript file (scripts/export.py format="
                          "torchscript), or run the ONNX file on whole windows")
    check_widths(None, MonitorMeta.from_dict(info, f"monitor: {p}"),
                 FoldScalers.from_dict(info.get("scalers"), f"monitor: {p}"), f"monitor: {p}")
    return model, info
