"""Monitor files beyond TorchScript: ONNX (ONNX Runtime, Python or C++) and ``torch.export``.

Both formats hold :class:`PortableMonitor`: the very feature extractor, scalers,
network and threshold of the TorchScript :class:`~navfail.monitor.module.Monitor`,
with the same inputs (raw windows ``(B, w, C)``) and outputs ``(probability,
alert)``. A graph in these formats cannot raise on bad values, so validation
becomes a **fail-safe**: a window whose pose or velocity is not finite or beyond
:data:`~navfail.monitor.inputs.MOTION_LIMIT` in magnitude, or that
has a negative range, or whose probability would not be a number, scores
probability 1.0 and alert True (never NaN, never silence). A NaN or +inf range
is "no echo" (the maximum range), as in the TorchScript monitor. Wrong shapes
are refused by the runtime (ONNX input shape; the exported program's guards).
The streaming ``push`` interface is the TorchScript monitor's; callers of these
formats keep the last ``w`` rows themselves.

Metadata (the TorchScript monitor's JSON) is the ONNX model's ``navfail.json``
metadata property, and the ``navfail.json`` extra file of the ``.pt2`` archive.
"""

from __future__ import annotations

import copy
import json
import logging
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch
from torch import Tensor, nn

from navfail.checks import ConfigError
from navfail.files import atomic_write_bytes
from navfail.monitor.inputs import fail_safe_tensor, flag_tensor
from navfail.monitor.module import Monitor, ScoringCore


class PortableMonitor(ScoringCore, nn.Module):
    """The monitor's scoring path with fail-safe validation (no exceptions in the graph)."""

    def __init__(self, monitor: Monitor) -> None:
        super().__init__()
        self.extractor = copy.deepcopy(monitor.extractor)
        self.extractor.sort_median = True  # nanmedian has no ONNX form; same values
        self.net = monitor.net
        self.use_raw = monitor.use_raw
        self.threshold = monitor.threshold
        self.max_range = monitor.max_range
        self.n_command = int(getattr(monitor, "n_command", 0))
        for name in ("feature_scale", "feature_shift", "raw_scale", "raw_shift", "cap"):
            self.register_buffer(name, getattr(monitor, name).clone(), persistent=False)

    def forward(self, raw: Tensor) -> tuple[Tensor, Tensor]:
        clean, broken = flag_tensor(raw.to(torch.float32), self.cap, self.max_range,
                                    n_command=self.n_command)
        x = clean if self.use_raw else self.extractor(clean)
        p = fail_safe_tensor(self.score_inputs(x).reshape(-1), broken)
        return p, p >= self.threshold


def _example(monitor: Monitor) -> Tensor:
    return torch.full((2, monitor.window, monitor.n_channels), 1.0)


def export_program(monitor: Monitor, out: str | Path, overwrite: bool = True) -> Path:
    """Save the monitor as a ``torch.export`` program (``.pt2``), batch size dynamic."""
    portable = PortableMonitor(monitor).eval()
    batch = torch.export.Dim("batch", min=1, max=1_000_000)
    with torch.no_grad():
        ep = torch.export.export(portable, (_example(monitor),),
                                 dynamic_shapes={"raw": {0: batch}})
    # into memory first: torch.export.save aborts the process on a full disk
    return atomic_write_bytes(Path(out), lambda buf: torch.export.save(
        ep, buf, extra_files={"navfail.json": monitor.metadata}), overwrite=overwrite)


def load_program(path: str | Path) -> tuple[Callable, dict]:
    """``(callable, metadata)`` of a ``.pt2`` monitor; the file is code: trusted sources only."""
    extra = {"navfail.json": ""}
    ep = torch.export.load(str(path), extra_files=extra)
    return ep.module(), json.loads(extra["navfail.json"])


#: Loggers of torch's ONNX exporter that report every pass at INFO (about 60 lines of
#: initializer deduplication per monitor): kept to warnings while navfail exports
_EXPORTER_LOGGERS = ("onnx_ir", "onnxscript")
#: The exporter's registry warns once per torchvision operator when torchvision is not
#: installed (it registers their ONNX forms); a monitor uses none of them: kept to errors
_REGISTRY_LOGGER = "torch.onnx._internal.exporter._registration"


def onnx_model(module: nn.Module, example: Tensor, output_names: list[str],
               opset: int = 18) -> Any:
    """``module`` as an ONNX model (``ModelProto``) on raw windows ``raw``, batch size
    dynamic, by torch's exporter (``dynamo=True``)."""
    quiet = [logging.getLogger(n) for n in _EXPORTER_LOGGERS]
    before = [q.level for q in quiet]
    registry = logging.getLogger(_REGISTRY_LOGGER)
    registry_level = registry.level
    # torch 2.13's own ONNX exporter trips pytree's LeafSpec deprecation internally
    with torch.no_grad(), warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r"`isinstance\(treespec, LeafSpec\)`",
                                category=FutureWarning)
        for q in quiet:
            q.setLevel(max(q.getEffectiveLevel(), logging.WARNING))
        registry.setLevel(logging.ERROR)
        try:
            prog = torch.onnx.export(module, (example,), dynamo=True, input_names=["raw"],
                                     output_names=output_names,
                                     dynamic_shapes={"raw": {0: torch.export.Dim("batch")}},
                                     opset_version=opset, verbose=False)
        finally:
            for q, level in zip(quiet, before, strict=True):
                q.setLevel(level)
            registry.setLevel(registry_level)
    return prog.model_proto


def export_onnx(monitor: Monitor, out: str | Path, overwrite: bool = True) -> Path:
    """Save the monitor as an ONNX model (opset 18), batch size dynamic."""
    try:
        import onnx
        import onnxscript  # noqa: F401  (torch's ONNX exporter needs it)
    except ImportError as e:
        raise ConfigError(f"format: onnx needs the onnx extra ({e.name} is missing): "
                         "pip install 'navfail[onnx]'") from None

    portable = PortableMonitor(monitor).eval()
    model = onnx_model(portable, _example(monitor), ["probability", "alert"])
    entry = model.metadata_props.add()
    entry.key, entry.value = "navfail.json", monitor.metadata
    return atomic_write_bytes(Path(out), lambda buf: onnx.save(model, buf), overwrite=overwrite)


def onnx_session(path: str | Path):
    """``(onnxruntime.InferenceSession, metadata)`` of an ONNX monitor."""
    import onnxruntime as ort

    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    meta = json.loads(sess.get_modelmeta().custom_metadata_map["navfail.json"])
    return sess, meta
