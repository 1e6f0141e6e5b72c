"""Feed a monitor one timestep at a time, at the robot's control rate.

Usage (``monitor.pt`` from ``scripts/export.py``; ``tests/test_monitor.py`` runs it)::

    monitor = StreamingMonitor("monitor.pt")
    out = monitor.push({"x": x, "y": y, "theta": theta, "v": v, "omega": omega,
                        "r0": r0, "r1": r1, "r2": r2, "r3": r3, "r4": r4,
                        "clearance": clearance})
    if out.ready and out.alert:
        slow_down()
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import torch

from navfail.monitor.module import load_script


@dataclass(frozen=True)
class Prediction:
    """One streaming result; ``ready`` is False until a whole window has been seen."""

    probability: float
    alert: bool
    ready: bool
    steps_needed: int


class StreamingMonitor:
    """A TorchScript monitor (file or module) behind ``push(step) -> Prediction``.

    ``step`` is a sequence in the monitor's channel order, or a mapping from
    channel name (``metadata["channels"]``) to value.
    """

    def __init__(self, monitor: str | Path | torch.jit.ScriptModule | torch.nn.Module) -> None:
        self.module = load_script(monitor) if isinstance(monitor, str | Path) else monitor
        self.metadata = json.loads(self.module.metadata)
        self.channels: list[str] = list(self.metadata["channels"])
        self.module.reset()

    def push(self, step: Sequence[float] | Mapping[str, float] | torch.Tensor) -> Prediction:
        if isinstance(step, Mapping):
            missing = [c for c in self.channels if c not in step]
            if missing:
                raise ValueError(f"step: missing channels {missing}; expected {self.channels}")
            step = [float(step[c]) for c in self.channels]
        t = torch.as_tensor(step, dtype=torch.float32).reshape(-1)
        if t.numel() != len(self.channels):
            raise ValueError(f"step: expected {len(self.channels)} values ({self.channels}), "
                             f"got {t.numel()}")
        p, alert, ready = self.module.push(t)
        return Prediction(p if ready else math.nan, bool(alert), bool(ready),
                          int(self.module.steps_needed()))

    def reset(self) -> None:
        """Forget the buffered steps (start of a new episode)."""
        self.module.reset()
