"""A tree monitor's own ensemble walked by one compiled call, one window at a time.

Speed twin of the ensemble in ONNX Runtime, kept for what it buys streaming:
``python -m benchmarks monitor`` (``StreamingMonitor.push`` 1.6x faster for XGBoost, 1.9x
for the forest).

A streaming tree monitor scores one feature vector per tick. ONNX Runtime's call on
one row costs about as much as the rest of the tick, and its ensemble's memory
evicts the caches the rest of the tick runs in (``python -m benchmarks monitor``
measures the push both ways). :func:`compile_ensemble` reads the file's own
``TreeEnsembleClassifier`` node (the thresholds, children and leaf values the
converters wrote; no second model) into flat arrays, and :func:`walk` scores a
window with every tree a level at a time and no data-dependent branch: each node
holds its two children, a leaf holds itself twice, so every tree takes the same
number of steps.

Every split stays exact in float32: the features are float32, and for a float32
``x`` and any threshold ``t``, ``x <= t`` holds exactly when ``x <= RD(t)`` and
``x < t`` exactly when ``x < RU(t)``, with ``RD``/``RU`` the float32 rounding down
and up. A feature that is not a number follows the node's missing-value rule in
ONNX Runtime instead (``walk`` answers NaN and the caller asks the session).

Only the shapes the project's converters write are read (a binary classifier, one
comparison mode, the sum of leaf values, no transform or the logistic); anything
else, or an ensemble whose walk disagrees with ONNX Runtime on probe vectors, is
left to ONNX Runtime (:func:`compile_ensemble` returns None).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np

#: Largest |walk - ONNX Runtime| on the probe vectors for the walk to be used.
PROBE_TOLERANCE = 1e-6


@dataclass(frozen=True)
class CompiledEnsemble:
    """Flat arrays of one ensemble (see the module): ``nodes (N, 3)`` int32 feature, true
    child, false child; ``thresholds (N,)`` float32 (+inf at a leaf); ``values (N,)``
    the positive class's leaf value (0 inside); ``roots (T,)``; ``params`` depth,
    strict (``<``) comparison, base value, logistic."""

    nodes: np.ndarray
    thresholds: np.ndarray
    values: np.ndarray
    roots: np.ndarray
    params: np.ndarray

    def __call__(self, features: np.ndarray, scale: np.ndarray) -> float:
        """The positive-class probability of one window's raw features ``(n,)``, with the
        fold's float32 scaler ``scale = [mean, std]``; NaN where a standardised feature
        is not a number."""
        return walk(features, scale, self.nodes, self.thresholds, self.values, self.roots,
                    self.params)


@nb.njit(cache=True, nogil=True)
def walk(features: np.ndarray, scale: np.ndarray, nodes: np.ndarray, thresholds: np.ndarray,
         values: np.ndarray, roots: np.ndarray, params: np.ndarray) -> float:
    """One window through every tree (:class:`CompiledEnsemble`); NaN if a standardised
    feature is not a number."""
    n = features.shape[0]
    z = np.empty(n, np.float32)
    for i in range(n):  # the training's float32 operations: (x - mean) / std
        z[i] = (np.float32(features[i]) - scale[0, i]) / scale[1, i]
        if z[i] != z[i]:
            return np.nan
    ks = roots.copy()
    depth, strict = int(params[0]), params[1] != 0.0
    for _ in range(depth):
        for t in range(ks.shape[0]):
            k = ks[t]
            x, c = z[nodes[k, 0]], thresholds[k]
            go_true = x < c if strict else x <= c
            ks[t] = nodes[k, 1] if go_true else nodes[k, 2]
    acc = params[2]
    for t in range(ks.shape[0]):
        acc += values[ks[t]]
    if params[3] != 0.0:
        return 1.0 / (1.0 + np.exp(-acc))
    return acc


def _attributes(node: Any) -> dict[str, Any]:
    from onnx import helper, numpy_helper

    out = {}
    for a in node.attribute:
        v = helper.get_attribute_value(a)
        out[a.name] = numpy_helper.to_array(v) if a.type == a.TENSOR else v
    return out


def _float32_bound(t: np.ndarray, strict: bool) -> np.ndarray:
    """Float32 thresholds with the same splits of float32 inputs: rounded down for
    ``x <= t``, up for ``x < t``."""
    f = t.astype(np.float32)
    wrong = f.astype(np.float64) > t if not strict else f.astype(np.float64) < t
    towards = np.float32(-np.inf) if not strict else np.float32(np.inf)
    return np.where(wrong, np.nextafter(f, towards), f)


def compile_ensemble(model: Any, session: Any | None = None) -> CompiledEnsemble | None:
    """The single ``TreeEnsembleClassifier`` of an ONNX ensemble graph (``model``) as flat
    arrays, or None where its shape is not one :func:`walk` reads. With an ONNX Runtime
    ``session`` of the same graph (input features, output probabilities (B, 2)), the
    walk must also agree with it on probe vectors."""
    nodes = [n for n in model.graph.node if n.op_type == "TreeEnsembleClassifier"]
    if len(model.graph.node) != 1 or len(nodes) != 1:
        return None
    a = _attributes(nodes[0])
    modes = {bytes(m) for m in a.get("nodes_modes", [])}
    post = bytes(a.get("post_transform", b"NONE"))
    class_ids = np.asarray(a.get("class_ids", []), np.int64)
    weights = a.get("class_weights_as_tensor", a.get("class_weights"))
    thresholds = a.get("nodes_values_as_tensor", a.get("nodes_values"))
    base = np.asarray(a.get("base_values_as_tensor", a.get("base_values", [0.0])), np.float64)
    strict = b"BRANCH_LT" in modes
    if (list(a.get("classlabels_int64s", [])) != [0, 1] or len(class_ids) == 0
            or (class_ids != 0).any() or len(base) > 1 or weights is None
            or thresholds is None or post not in (b"NONE", b"LOGISTIC")
            or not modes <= {b"LEAF", b"BRANCH_LT" if strict else b"BRANCH_LEQ"}):
        return None
    tree = np.asarray(a["nodes_treeids"], np.int64)
    node_id = np.asarray(a["nodes_nodeids"], np.int64)
    width = int(node_id.max()) + 1
    keys = tree * width + node_id
    order = np.argsort(keys, kind="stable")
    if len(np.unique(keys)) != len(keys):
        return None

    def index(t: Any, ids: Any) -> np.ndarray:
        k = np.asarray(t, np.int64) * width + np.asarray(ids, np.int64)
        pos = np.searchsorted(keys[order], k).clip(0, len(keys) - 1)
        if not (keys[order][pos] == k).all():
            raise KeyError
        return order[pos]

    leaf = np.array([bytes(m) == b"LEAF" for m in a["nodes_modes"]])
    n = len(tree)
    me = np.arange(n)
    try:
        yes = np.where(leaf, me, index(tree, a["nodes_truenodeids"]))
        no = np.where(leaf, me, index(tree, a["nodes_falsenodeids"]))
        at = index(a["class_treeids"], a["class_nodeids"])
        roots = index(np.unique(tree), np.zeros(len(np.unique(tree)), np.int64))
    except KeyError:  # a child or a leaf weight that names no node
        return None
    values = np.zeros(n)
    np.add.at(values, at, np.asarray(weights, np.float64))
    feature = np.where(leaf, 0, np.asarray(a["nodes_featureids"], np.int64))
    thr = np.where(leaf, np.inf, _float32_bound(np.asarray(thresholds, np.float64), strict))
    depth, frontier = 0, roots
    while len(frontier) and depth <= n:  # a cycle would never end
        inner = frontier[~leaf[frontier]]
        if not len(inner):
            break
        depth += 1
        frontier = np.concatenate([yes[inner], no[inner]])
    if depth > n:
        return None
    out = CompiledEnsemble(
        np.ascontiguousarray(np.stack([feature, yes, no], 1), np.int32),
        np.ascontiguousarray(thr, np.float32), values, roots.astype(np.int32),
        np.array([depth, float(strict), float(base[0]) if len(base) else 0.0,
                  float(post == b"LOGISTIC")]))
    if session is not None and not _agrees(out, session, int(feature.max()) + 1, thr[~leaf],
                                           feature[~leaf]):
        return None
    return out


def _agrees(ens: CompiledEnsemble, session: Any, n_features: int, thresholds: np.ndarray,
            features: np.ndarray) -> bool:
    """The walk against ONNX Runtime on probe vectors: zeros, Gaussian draws, and draws
    whose every feature sits exactly on one of its own split thresholds."""
    rng = np.random.default_rng(0)
    width = session.get_inputs()[0].shape[1]
    n = width if isinstance(width, int) else n_features
    probe = [np.zeros(n, np.float32), *rng.standard_normal((16, n)).astype(np.float32)]
    for _ in range(16):
        x = rng.standard_normal(n).astype(np.float32)
        for f in range(n):
            on = thresholds[features == f]
            if len(on):
                x[f] = on[rng.integers(len(on))]
        probe.append(x)
    x = np.stack(probe)
    dtype = np.float64 if session.get_inputs()[0].type == "tensor(double)" else np.float32
    ref = session.run(None, {session.get_inputs()[0].name: x.astype(dtype)})[-1][:, 1]
    identity = np.stack([np.zeros(n, np.float32), np.ones(n, np.float32)])
    got = np.array([ens(row.astype(np.float64), identity) for row in x])
    return bool(np.all(np.abs(got - ref) <= PROBE_TOLERANCE))
