"""The monitor's input rules and fail-safe, written once for every way of scoring.

The channels and their contract are :mod:`navfail.channels`'. The rules:

- pose and velocity must be finite and within :data:`MOTION_LIMIT` in magnitude (no
  robot is a million metres from its start or turns a million rad/s; beyond that the
  float32 features would overflow): otherwise an error naming the channel; so must the
  command channels, last in a timestep where a monitor reads them (``n_command``);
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
    COMMAND_CHANNELS,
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


def command_error(channel: str, value: float) -> str:
    """The message for a command value the rules refuse."""
    what = "NaN" if math.isnan(value) else ("infinite" if math.isinf(value)
                                            else "beyond +-1e6")
    return "command channel '" + channel + "' is " + what + " (must be finite and within +-1e6)"


def _first_bad_motion(x: Tensor, limit: float, n_command: int) -> str:
    c = x.shape[-1]
    names = ["x", "y", "theta", "v", "omega"]
    for k in range(5):
        bad = ~(x[..., k].reshape(-1).abs() <= limit)
        if bool(bad.any()):
            return motion_error(names[k], float(x[..., k].reshape(-1)[bad.nonzero()[0, 0]]))
    commands = ["cmd_v", "cmd_omega"]
    for k in range(n_command):
        col = x[..., c - n_command + k].reshape(-1)
        bad = ~(col.abs() <= limit)
        if bool(bad.any()):
            return command_error(commands[k], float(col[bad.nonzero()[0, 0]]))
    return "pose or velocity channels 0-4 are invalid"


def clean_tensor(x: Tensor, cap: Tensor, max_range: float, name: str,
                 limit: float, n_command: int = 0) -> Tensor:
    """``(..., C)`` readings checked (``ValueError`` naming ``name`` and the channel) and
    cleaned: no echo and longer ranges at the maximum range (``cap``: +inf for the
    motion and command channels, the maximum range for the others; the last
    ``n_command`` channels are commands). TorchScript-compatible, so the motion ``limit``
    is an argument (:data:`MOTION_LIMIT`; TorchScript reads no globals)."""
    c = x.shape[-1]
    # the largest magnitude is NaN if any value is: one reduction covers both cases
    ok = float(x[..., :5].abs().amax()) <= limit
    if n_command > 0:
        ok = ok and float(x[..., c - n_command:].abs().amax()) <= limit
    if not ok:
        raise ValueError(name + ": " + _first_bad_motion(x, limit, n_command))
    if bool((x[..., 5:c - n_command] < 0).any()):
        raise ValueError(name + ": " + range_error())
    # the motion and command channels are finite here, so only ranges change
    return torch.minimum(torch.nan_to_num(x, nan=max_range, posinf=max_range), cap)


def command_cap(n_channels: int, max_range: float, n_command: int = 0) -> Tensor:
    """The ``cap`` of :func:`clean_tensor`: +inf for the motion and command channels, the
    maximum range for the distances between them."""
    return torch.cat([torch.full((5,), math.inf),
                      torch.full((n_channels - 5 - n_command,), max_range),
                      torch.full((n_command,), math.inf)])


def flag_tensor(x: Tensor, cap: Tensor, max_range: float,
                limit: float = MOTION_LIMIT, n_command: int = 0) -> tuple[Tensor, Tensor]:
    """``(clean windows, broken)`` for ``(B, w, C)`` windows, for graphs that cannot
    raise: ``broken[b]`` where window ``b`` breaks a rule (its values are then replaced
    by harmless ones; it must score :func:`fail_safe_tensor`'s alert)."""
    c = x.shape[2]
    motion, ranges = x[:, :, :5], x[:, :, 5:c - n_command]
    finite = motion.abs() <= limit  # False for NaN
    broken = (~finite).flatten(1).any(dim=1) | (ranges < 0).flatten(1).any(dim=1)
    motion = torch.where(finite, motion, torch.zeros_like(motion))
    ranges = torch.clamp(torch.nan_to_num(ranges, nan=max_range, posinf=max_range), min=0.0)
    parts = [motion, ranges]
    if n_command > 0:
        cmd = x[:, :, c - n_command:]
        cmd_ok = cmd.abs() <= limit
        broken = broken | (~cmd_ok).flatten(1).any(dim=1)
        parts.append(torch.where(cmd_ok, cmd, torch.zeros_like(cmd)))
    return torch.minimum(torch.cat(parts, dim=2), cap), broken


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


def clean_array(rows: np.ndarray, max_range: float, name: str = "rows",
                n_command: int = 0) -> np.ndarray:
    """:func:`clean_tensor` for ``(n, C)`` NumPy rows (float32), raising
    :class:`~navfail.checks.ConfigError`."""
    rows = np.asarray(rows, dtype=np.float32)
    c = rows.shape[1]
    for first, names, message in ((0, MOTION_CHANNELS, motion_error),
                                  (c - n_command, COMMAND_CHANNELS[:n_command],
                                   command_error)):
        values = np.abs(rows[:, first:first + len(names)])
        if not values.max(initial=0.0) <= MOTION_LIMIT:  # NaN fails too
            ok = values <= MOTION_LIMIT
            k = int((~ok.all(axis=0)).argmax())
            value = rows[int((~ok[:, k]).argmax()), first + k]
            raise ConfigError(f"{name}: {message(names[k], float(value))}")
    ranges = rows[:, N_MOTION:c - n_command]
    if (ranges < 0).any():
        raise ConfigError(f"{name}: {range_error()}")
    out = rows.copy()
    out[:, N_MOTION:c - n_command] = clean_ranges(ranges, max_range)
    return out


def clean_step(row: Sequence[float], max_range: float, name: str = "step",
               channels: Sequence[str] | None = None, n_command: int = 0) -> list[float]:
    """One timestep (plain floats, the streaming monitor's fast path) checked and cleaned
    by the same rules; ``channels`` names the distance channels in the errors; the last
    ``n_command`` values are commands."""
    out = list(row)
    for k in range(N_MOTION):
        if not abs(out[k]) <= MOTION_LIMIT:
            raise ConfigError(f"{name}: {motion_error(MOTION_CHANNELS[k], out[k])}")
    first_command = len(out) - n_command
    for k in range(n_command):
        if not abs(out[first_command + k]) <= MOTION_LIMIT:
            raise ConfigError(f"{name}: "
                              f"{command_error(COMMAND_CHANNELS[k], out[first_command + k])}")
    for k in range(N_MOTION, first_command):
        r = out[k]
        if r < 0:
            which = channels[k] if channels is not None else f"channel {k}"
            raise ConfigError(f"{name}: range reading {which!r} is {r}; {range_error()}")
        if not r <= max_range:  # no echo (NaN, +inf) or beyond the maximum range
            out[k] = max_range
    return out
