"""The scripted monitor: raw window -> features -> scaler -> model -> (probability, alert).

:class:`Monitor` is an ``nn.Module`` that :func:`torch.jit.script` compiles whole,
so one file holds the path from raw sensor data to a decision and loads with
``torch.jit.load`` where navfail is not installed.

Inputs are raw windows ``(B, w, C)`` with the channels of
``metadata["channels"]`` (pose x, y in m, heading in rad, v in m/s, omega in
rad/s, then each range reading in m). Validation happens inside the module: a wrong
rank, window length or channel count is an error naming what was expected, and the
values follow the input rules of :mod:`navfail.monitor.inputs` (an error for a pose
or velocity that is NaN, infinite or huge, or a negative range; no echo at the
maximum range; a NaN probability alerts).

``push(step)`` keeps a ring buffer of the last ``w`` steps for callers that feed
one timestep at a time at their control rate; until the buffer is full it
returns ``ready = False`` and a NaN probability.
"""

from __future__ import annotations

import io
import warnings
from pathlib import Path

import torch
from torch import Tensor, nn

from navfail.checks import ConfigError, bounded, check_threshold
from navfail.features import FeatureExtractor
from navfail.monitor.inputs import MOTION_LIMIT, clean_tensor, command_cap, fail_safe_tensor


class ScoringCore:
    """The scoring core every way of running a monitor shares: the network's input (the
    21 window features, or the clean raw window for a raw-window network) -> the fold's
    scaler -> the network -> sigmoid -> the fail-safe probability. A mixin of
    :class:`Monitor` (scripted with it, exported as ``score_inputs``) and of the ONNX and
    ``torch.export`` wrapper; the streaming monitor and the lockstep loop call the
    scripted method."""

    @torch.jit.export
    def score_inputs(self, x: Tensor) -> Tensor:
        """Fail-safe probabilities of a batch of network inputs."""
        if self.use_raw:
            z = torch.addcmul(self.raw_shift, x, self.raw_scale)
        else:
            z = torch.addcmul(self.feature_shift, x, self.feature_scale)
        return fail_safe_tensor(torch.sigmoid(self.net(z)))


class Monitor(ScoringCore, nn.Module):
    """Raw windows in, failure probability and alert out."""

    def __init__(self, extractor: FeatureExtractor, net: nn.Module, use_raw: bool,
                 feature_mean: Tensor, feature_std: Tensor, raw_mean: Tensor, raw_std: Tensor,
                 threshold: float, window: int, metadata: str = "{}") -> None:
        super().__init__()
        check_threshold(threshold)
        self.extractor = extractor
        self.net = net
        self.use_raw = bool(use_raw)
        self.register_buffer("feature_mean", feature_mean.to(torch.float32).reshape(-1))
        self.register_buffer("feature_std", feature_std.to(torch.float32).reshape(-1))
        self.register_buffer("raw_mean", raw_mean.to(torch.float32).reshape(-1))
        self.register_buffer("raw_std", raw_std.to(torch.float32).reshape(-1))
        # (x - mean) / std as one fused x * scale + shift
        self.register_buffer("feature_scale", 1.0 / self.feature_std, persistent=False)
        self.register_buffer("feature_shift", -self.feature_mean / self.feature_std,
                             persistent=False)
        self.register_buffer("raw_scale", 1.0 / self.raw_std, persistent=False)
        self.register_buffer("raw_shift", -self.raw_mean / self.raw_std, persistent=False)
        self.threshold = float(threshold)
        self.window = int(window)
        self.n_channels = extractor.n_channels
        self.max_range = float(extractor.max_range)
        self.motion_limit = MOTION_LIMIT
        self.metadata = metadata
        # the command channels, last, follow the motion rules
        self.n_command = 2 if extractor.command else 0
        # ranges and (sensing "paper") the clearance channel are capped at the max range
        self.register_buffer("cap", command_cap(self.n_channels, self.max_range,
                                                self.n_command), persistent=False)
        # a long history is ready once the features' window is full: before, it repeats
        # the first step (as the training windows do at an episode's start)
        self.ready_after = int(extractor.window) if extractor.history > 0 else self.window
        self.register_buffer("ring", torch.zeros(self.window, self.n_channels))
        self.filled = 0

    def validate(self, raw: Tensor) -> Tensor:
        """Check shape and values; return the window with dropped readings at max range."""
        if raw.dim() != 3:
            raise ValueError("raw: expected a batch of windows (B, w, C), got "
                             + str(raw.dim()) + " dimensions")
        if raw.shape[0] == 0:
            raise ValueError("raw: empty batch (0 windows); pass at least one window")
        if raw.shape[1] != self.window:
            raise ValueError("raw: expected windows of " + str(self.window) + " steps, got "
                             + str(raw.shape[1]))
        if raw.shape[2] != self.n_channels:
            raise ValueError("raw: expected " + str(self.n_channels)
                             + " channels (x, y, theta, v, omega, ranges[, clearance]), got "
                             + str(raw.shape[2]))
        return self._clean(raw.to(torch.float32), "raw")

    def _clean(self, x: Tensor, name: str) -> Tensor:
        """The input rules (:func:`navfail.monitor.inputs.clean_tensor`) on ``(..., C)``."""
        return clean_tensor(x, self.cap, self.max_range, name, self.motion_limit,
                            self.n_command)

    def probability(self, raw: Tensor) -> Tensor:
        """Failure probability of each (validated) window."""
        return self.score_inputs(raw if self.use_raw else self.extractor(raw))

    def _scored(self, clean: Tensor) -> Tensor:
        with torch.no_grad():
            return self.probability(clean)

    def forward(self, raw: Tensor) -> tuple[Tensor, Tensor]:
        p = self._scored(self.validate(raw))
        return p, p >= self.threshold

    @torch.jit.export
    def push(self, step: Tensor) -> tuple[float, bool, bool]:
        """Feed one timestep ``(C,)``; returns ``(probability, alert, ready)``."""
        if step.dim() != 1 or step.shape[0] != self.n_channels:
            raise ValueError("step: expected one timestep of " + str(self.n_channels)
                             + " channels")
        # each step is checked as it arrives, so the buffer only ever holds clean steps
        clean = self._clean(step.to(torch.float32).reshape(1, -1), "step")
        if self.filled == 0:  # the first step fills the history before it
            self.ring = clean.repeat(self.window, 1)
        else:
            self.ring = torch.cat([self.ring[1:], clean], dim=0)
        if self.filled < self.ready_after:
            self.filled += 1
        if self.filled < self.ready_after:
            return float("nan"), False, False
        p = self._scored(self.ring.unsqueeze(0))[0]
        return float(p.item()), bool((p >= self.threshold).item()), True

    @torch.jit.export
    def reset(self) -> None:
        """Empty the streaming buffer (call between episodes)."""
        self.ring = torch.zeros(self.window, self.n_channels)
        self.filled = 0

    @torch.jit.export
    def steps_needed(self) -> int:
        """How many more ``push`` calls before the first prediction."""
        return self.ready_after - self.filled


# TorchScript is the monitor format users asked for; torch 2.13 marks torch.jit.script /
# save / load deprecated. navfail calls them deliberately, only through these three
# helpers, and silences exactly that deprecation here (ONNX and torch.export are the
# formats that outlive it: navfail.monitor.formats).
_JIT_DEPRECATED = r"`torch\.jit\.(script|save|load)` is deprecated"


def script(module: torch.nn.Module) -> torch.jit.ScriptModule:
    """``torch.jit.script`` without its deprecation warning (deliberate use)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=_JIT_DEPRECATED, category=DeprecationWarning)
        return torch.jit.script(module)


def save_script(module: torch.jit.ScriptModule, f: str | Path | io.BytesIO, extra: dict
                ) -> None:
    """``torch.jit.save`` with extra files, to a file or a buffer, without its deprecation
    warning. Files are better written through a buffer
    (:func:`navfail.files.atomic_write_bytes`): on a full disk ``torch.jit.save`` to a path
    aborts the process."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=_JIT_DEPRECATED, category=DeprecationWarning)
        torch.jit.save(module, f if isinstance(f, io.BytesIO) else str(f), _extra_files=extra)


def load_script(path: str | Path, field: str = "monitor") -> torch.jit.ScriptModule:
    """A navfail TorchScript monitor from ``path`` (``torch.jit.load`` without its
    deprecation warning). Anything else, a checkpoint, a pickle or a TorchScript file
    that is not a navfail monitor, is a clear error naming the file. The file is code:
    load only monitors from a trusted source."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{field}: no such file {p}")
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=_JIT_DEPRECATED, category=DeprecationWarning)
        try:
            m = torch.jit.load(str(p))
        except (RuntimeError, ValueError, OSError) as e:
            first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            raise ConfigError(f"{field}: {p} is not a TorchScript file ({bounded(first, 200)}); "
                              "a training checkpoint (.ckpt) becomes a monitor with "
                              "scripts/export.py") from None
    return check_monitor(m, f"{field}: {p}")


def check_monitor(m: object, where: str = "monitor") -> torch.jit.ScriptModule:
    """``m`` if it is a navfail monitor (metadata, push, reset) with finite weights; else a
    :class:`ConfigError` saying what it is."""
    if not (hasattr(m, "metadata") and hasattr(m, "push") and hasattr(m, "reset")):
        what = "TorchScript but " if isinstance(m, torch.jit.ScriptModule) else ""
        raise ConfigError(f"{where} is {what}not a navfail monitor ({type(m).__name__}: no "
                          "metadata, push or reset); export one with scripts/export.py")
    bad = [n for n, t in [*m.named_parameters(), *m.named_buffers()]
           if t.is_floating_point() and n not in ("cap",) and not bool(torch.isfinite(t).all())]
    if bad:
        raise ConfigError(f"{where}: weights {bad[:5]} are not finite (NaN or infinite); such a "
                          "monitor would alert on every window")
    return m

