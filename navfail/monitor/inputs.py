"""The monitor's input rules and fail-safe, written once for every way of scoring.

The channels and their contract are :mod:`navfail.channels`'. The rules:

- pose and velocity must be finite and within :data:`MOTION_LIMIT` in magnitude (no
  robot is a million metres from its start or turns a million rad/s; beyond that the
  float32 features would overflow): otherwise an error naming the channel;
- a range reading must be ``>= 0``: otherwise an error;
- a NaN or +inf range is *no echo* and reads as the maximum range, which is what a real
  ultrasound or LiDAR returns for a dropped reading; longer readings are clipped to it;
- a probability that is not a number (a network that overflows) is 1.0, an alert: a
  monitor never answers NaN and silence (:func:`fail_safe`).

Three twins apply them: :func:`clean_tensor` (TorchScript-compatible, for the scripted
monitor; it raises ``ValueError``, as TorchScript cannot raise navfail's own type),
:func:`flag_tensor` (for graphs that cannot raise, ONNX and ``torch.export``: a window
that breaks a rule is flagged, and scores the fail-safe alert), and the NumPy
:func:`clean_array` / :func:`clean_step` (streaming and batch statistics; they raise
:class:`~navfail.checks.ConfigError`). The messages are :func:`motion_error` and
:func:`range_error` in all of them.

>>> clean_step([0.0, 0.0, 0.0, 0.5, 0.0, float("nan"), 7.0], max_range=5.0)
[0.0, 0.0, 0.0, 0.5, 0.0, 5.0, 5.0]
>>> try:
...     clean_step([0.0, 0.0, 0.0, float("inf"), 0.0, 1.0], max_range=5.0)
... except ConfigError as e:
...     print(e)
step: pose or velocity channel 'v' is infinite (must be finite and within +-1e6)
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import torch
from torch import Tensor

from navfail.channels import (
    MOTION_CHANNELS,
    MOTION_LIMIT,
    N_MOTION,
    clean_ranges,
)
from navfail.checks import ConfigError


def range_error() -> str:
    """The message for a negative range (a function: TorchScript reads no globals)."""
    return "range readings must be >= 0 (NaN or +inf mean no echo)"


def motion_error(channel: str, value: float) -> str:
    """The message for a pose or velocity value the rules refuse (the value described in
    words, so that TorchScript and Python print it alike)."""
    what = "NaN" if math.isnan(value) else ("infinite" if math.isinf(value)
                                            else "beyond +-1e6")
    return ("pose or velocity channel '" + channel + "' is " + what
            + " (must be finite and within +-1e6)")


def _first_bad_motion(x: Tensor, limit: float) -> str:
    ok = (x[..., :5].abs() <= limit).reshape(-1, 5)
    names = ["x", "y", "theta", "v", "omega"]
    for k in range(5):
        bad = ~ok[:, k]
        if bool(bad.any()):
            value = x[..., k].reshape(-1)[bad.nonzero()[0, 0]]
            return motion_error(names[k], float(value))
    return "pose or velocity channels 0-4 are invalid"


def clean_tensor(x: Tensor, cap: Tensor, max_range: float, name: str,
                 limit: float) -> Tensor:
    """``(..., C)`` readings checked (``ValueError`` naming ``name`` and the channel) and
    cleaned: no echo and longer ranges at the maximum range (``cap``: +inf for the
    motion channels, the maximum range for the others). TorchScript-compatible, so the
    motion ``limit`` is an argument (:data:`MOTION_LIMIT`; TorchScript reads no
    globals)."""
    # the largest magnitude is NaN if any value is: one reduction covers both cases
    if not float(x[..., :5].abs().amax()) <= limit:
        raise ValueError(name + ": " + _first_bad_motion(x, limit))
    if bool((x[..., 5:] < 0).any()):
        raise ValueError(name + ": " + range_error())
    # the motion channels are finite here, so only ranges change
    return torch.minimum(torch.nan_to_num(x, nan=max_range, posinf=max_range), cap)


def flag_tensor(x: Tensor, cap: Tensor, max_range: float,
                limit: float = MOTION_LIMIT) -> tuple[Tensor, Tensor]:
    """``(clean windows, broken)`` for ``(B, w, C)`` windows, for graphs that cannot
    raise: ``broken[b]`` where window ``b`` breaks a rule (its values are then replaced
    by harmless ones; it must score :func:`fail_safe_tensor`'s alert)."""
    motion, ranges = x[:, :, :5], x[:, :, 5:]
    finite = motion.abs() <= limit  # False for NaN
    broken = (~finite).flatten(1).any(dim=1) | (ranges < 0).flatten(1).any(dim=1)
    motion = torch.where(finite, motion, torch.zeros_like(motion))
    ranges = torch.clamp(torch.nan_to_num(ranges, nan=max_range, posinf=max_range), min=0.0)
    return torch.minimum(torch.cat([motion, ranges], dim=2), cap), broken


def fail_safe_tensor(p: Tensor, broken: Tensor | None = None) -> Tensor:
    """Probability 1 (an alert) where ``p`` is not a number or the input was broken."""
    bad = torch.isnan(p) if broken is None else (broken | torch.isnan(p))
    return torch.where(bad, torch.ones_like(p), p)


def fail_safe(p: float) -> float:
    """:func:`fail_safe_tensor` for one probability."""
    return 1.0 if p != p else p


def fail_safe_array(p: np.ndarray) -> np.ndarray:
    """:func:`fail_safe_tensor` for a NumPy array."""
    return np.where(np.isnan(p), 1.0, p)


def clean_array(rows: np.ndarray, max_range: float, name: str = "rows") -> np.ndarray:
    """:func:`clean_tensor` for ``(n, C)`` NumPy rows (float32), raising
    :class:`~navfail.checks.ConfigError`."""
    rows = np.asarray(rows, dtype=np.float32)
    motion = np.abs(rows[:, :N_MOTION])
    if not motion.max(initial=0.0) <= MOTION_LIMIT:  # NaN fails too
        ok = motion <= MOTION_LIMIT
        k = int((~ok.all(axis=0)).argmax())
        value = rows[int((~ok[:, k]).argmax()), k]
        raise ConfigError(f"{name}: {motion_error(MOTION_CHANNELS[k], float(value))}")
    if (rows[:, N_MOTION:] < 0).any():
        raise ConfigError(f"{name}: {range_error()}")
    out = rows.copy()
    out[:, N_MOTION:] = clean_ranges(rows[:, N_MOTION:], max_range)
    return out


def clean_step(row: Sequence[float], max_range: float, name: str = "step",
               channels: Sequence[str] | None = None) -> list[float]:
    """One timestep (plain floats, the streaming monitor's fast path) checked and cleaned
    by the same rules; ``channels`` names the distance channels in the errors."""
    out = list(row)
    for k in range(N_MOTION):
        if not abs(out[k]) <= MOTION_LIMIT:
            raise ConfigError(f"{name}: {motion_error(MOTION_CHANNELS[k], out[k])}")
    for k in range(N_MOTION, len(out)):
        r = out[k]
        if r < 0:
            which = channels[k] if channels is not None else f"channel {k}"
            raise ConfigError(f"{name}: range reading {which!r} is {r}; {range_error()}")
        if not r <= max_range:  # no echo (NaN, +inf) or beyond the maximum range
            out[k] = max_range
    return out
