"""Feed a monitor one timestep at a time, at the robot's control rate.

Usage (``monitor.pt`` from ``scripts/export.py``; ``tests/test_monitor.py`` runs it)::

    monitor = StreamingMonitor("monitor.pt")
    out = monitor.push({"x": x, "y": y, "theta": theta, "v": v, "omega": omega,
                        "r0": r0, "r1": r1, "r2": r2, "r3": r3, "r4": r4,
                        "clearance": clearance})
    if out.ready and out.alert:
        slow_down()

Each step is checked as it arrives with the monitor's own rules (NaN or infinite
pose or velocity, or beyond :data:`navfail.monitor.inputs.MOTION_LIMIT`: an error
naming the channel; a negative range: an error; NaN or +inf range: no echo, the
maximum range). The window's features are then updated incrementally
(:class:`navfail.monitor.incremental.WindowStatistics`) instead of recomputed,
and the project's networks (logistic, MLP, 1D-conv) run as NumPy products of
their own weights (:func:`~navfail.monitor.numpy_networks.numpy_network`; any other
network is scored by the file's own batch call on the buffered window), so a tick
costs a fraction of a full window (``python -m benchmarks monitor`` measures both).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from navfail.checks import ConfigError, brief
from navfail.mission import MissionFrame
from navfail.monitor.incremental import WindowStatistics, extractor_settings, window_settings
from navfail.monitor.inputs import clean_step, fail_safe
from navfail.monitor.meta import MonitorMeta
from navfail.monitor.module import check_monitor, load_script
from navfail.monitor.numpy_networks import numpy_network


@dataclass(frozen=True)
class Prediction:
    """One streaming result; ``ready`` is False until a whole window has been seen."""

    probability: float
    alert: bool
    ready: bool
    steps_needed: int


class StreamingMonitor:
    """A TorchScript monitor (file or module), or a tree monitor's ONNX file, behind
    ``push(step) -> Prediction``.

    ``step`` is a sequence in the monitor's channel order, or a mapping from
    channel name (``metadata["channels"]``) to value. Probabilities equal the
    monitor's batch answer on the same window up to float32 rounding.
    """

    def __init__(self, monitor: str | Path | torch.jit.ScriptModule | torch.nn.Module,
                 mission: tuple[Sequence[float], Sequence[float]] | None = None) -> None:
        self.tree = None
        self.frame: MissionFrame | None = None
        if isinstance(monitor, str | Path) and str(monitor).endswith(".trees.onnx"):
            raise ConfigError(f"monitor: {monitor} is a tree checkpoint, not a monitor; make "
                              f"its monitor with scripts/export.py ckpt={monitor} (it writes "
                              "<name>.monitor.onnx) and stream that")
        if isinstance(monitor, str | Path) and str(monitor).endswith(".onnx"):
            self._init_tree(monitor)
            self.set_mission(mission)
            return
        if isinstance(monitor, str | Path) and str(monitor).endswith(".pt2"):
            raise ConfigError(f"monitor: {monitor} is a torch.export program, which scores "
                              "whole windows (torch.export.load); stream its TorchScript "
                              "file (scripts/export.py format=torchscript)")
        self.module = (load_script(monitor) if isinstance(monitor, str | Path)
                       else check_monitor(monitor))
        m = self.module
        self.metadata = json.loads(m.metadata)
        self.meta = MonitorMeta.from_dict(self.metadata, f"monitor {monitor}"
                                          if isinstance(monitor, str | Path) else "monitor")
        self.channels: list[str] = list(self.meta.channels or ())
        self.window = int(m.window)
        self.n_channels = int(m.n_channels)
        self.max_range = float(m.max_range)
        self.threshold = float(m.threshold)
        self.use_raw = bool(m.use_raw)
        self.net = m.net
        scale, shift = (m.raw_scale, m.raw_shift) if self.use_raw else (m.feature_scale,
                                                                       m.feature_shift)
        self.scale, self.shift = scale.detach().clone(), shift.detach().clone()
        # the project's networks run as NumPy products of their weights, scaler folded in
        self.fast = numpy_network(self.net, self.scale, self.shift,
                                  self.window)
        self.stats = WindowStatistics(**extractor_settings(m))
        self.ready_after = int(getattr(m, "ready_after", self.window))
        # a raw-window network reads the last w clean steps: a ring, oldest first
        self.ring = np.zeros((self.window, self.n_channels))
        self.filled = 0
        self.set_mission(mission)

    @property
    def training_mission(self) -> tuple[tuple[float, float], tuple[float, float]] | None:
        """The ``(start, goal)`` the monitor's features were trained in (metres)."""
        fc = self.meta.feature_config or {}
        if "start" not in fc or "goal" not in fc:
            return None
        return tuple(map(float, fc["start"])), tuple(map(float, fc["goal"]))

    def set_mission(self, mission: tuple[Sequence[float], Sequence[float]] | None) -> None:
        """Where the robot starts and where it goes, ``((x0, y0), (xg, yg))`` in the frame
        of the poses it pushes (its odometry or map frame): each pose is moved into the
        training mission's frame (:class:`navfail.mission.MissionFrame`). A new mission
        starts a new window (:meth:`reset`). ``None``: the poses are in the training
        frame already (:attr:`training_mission`), as the simulator's are."""
        if mission is None:
            self.frame = None
        else:
            ref = self.training_mission
            if ref is None:
                raise ConfigError("mission: this monitor's record names no training mission "
                                  "(feature_config start and goal); push poses in its frame")
            try:
                start, goal = mission
                self.frame = MissionFrame(start, goal, *ref)
            except (TypeError, ValueError) as e:
                raise ConfigError(f"mission: {e if isinstance(e, ValueError) else ''}"
                                  " give ((start_x, start_y), (goal_x, goal_y)) in metres"
                                  ) from None
        self.reset()

    def _init_tree(self, path: str | Path) -> None:
        """A tree monitor (``*.monitor.onnx`` of XGBoost or a forest): incremental features,
        then the file's own ensemble (:class:`~navfail.monitor.trees.TreeScorer`)."""
        from navfail.features import FeatureExtractor
        from navfail.monitor.meta import FoldScalers
        from navfail.monitor.trees import TreeScorer, load_tree_monitor

        model, self.metadata = load_tree_monitor(path)
        self.meta = MonitorMeta.from_dict(self.metadata, f"monitor {path}")
        self.module = None
        self.channels = list(self.meta.channels or ())
        self.window = int(self.meta.window)
        self.n_channels = len(self.channels)
        fx = FeatureExtractor(**self.meta.feature_config)
        self.max_range = float(fx.max_range)
        self.threshold = float(self.meta.threshold)
        self.use_raw = False
        self.fast = None
        self.tree = TreeScorer(model, FoldScalers.from_dict(self.metadata.get("scalers"),
                                                            f"monitor {path}"))
        self.stats = WindowStatistics(**window_settings(fx, self.window))
        self.ready_after = self.stats.w
        self.ring = np.zeros((self.window, self.n_channels))
        self.filled = 0

    def push(self, step: Sequence[float] | Mapping[str, float] | torch.Tensor) -> Prediction:
        """Feed one timestep; a bad step raises and leaves the buffer unchanged."""
        row = self._clean(step)
        if self.use_raw:  # the network reads the raw window: no statistics to keep
            if self.filled == 0:  # a long history repeats the first step before it
                self.ring[:] = row
            else:
                self.ring[:-1] = self.ring[1:]
                self.ring[-1] = row
            self.filled = min(self.filled + 1, self.ready_after)
            ready = self.filled == self.ready_after
        else:
            ready = self.stats.push(row)
        if not ready:
            return Prediction(math.nan, False, False, self.steps_needed())
        if self.tree is not None:
            p = fail_safe(self.tree(self.stats.features()))
        elif self.fast is not None:
            z = self.fast(self.ring if self.use_raw else self.stats.features())
            p = fail_safe(_sigmoid(z))  # as the batch monitor: never NaN and silence
        else:
            p = self._module_probability()
        return Prediction(p, p >= self.threshold, True, 0)

    def _module_probability(self) -> float:
        """Any other network (or a file exported before networks said what they are): the
        file's own batch call on the buffered clean window, its scoring core and
        fail-safe included."""
        window = self.ring if self.use_raw else np.array(self.stats.window_rows)
        with torch.no_grad():
            p, _ = self.module(torch.from_numpy(window.astype(np.float32)[None]))
        return float(p[0])

    def _clean(self, step) -> list[float]:
        if isinstance(step, Mapping):
            missing = [c for c in self.channels if c not in step]
            extra = [c for c in step if c not in self.channels]
            if missing or extra:
                raise ConfigError(f"step: missing channels {missing}, unknown {brief(extra)}; "
                                  f"expected {self.channels}")
            step = [step[c] for c in self.channels]
        if isinstance(step, torch.Tensor):
            step = step.detach().cpu().numpy()
        try:
            arr = np.asarray(step)
        except (ValueError, OverflowError) as e:  # ragged, or an integer beyond any float
            raise ConfigError(f"step: expected {self.n_channels} numbers ({self.channels}), "
                              f"got {brief(step, 80)} ({e})") from None
        if arr.ndim != 1 or arr.dtype.kind not in "fiu":  # no text, None, bool or nesting
            raise ConfigError(f"step: expected one timestep of {self.n_channels} numbers "
                              f"({self.channels}), got {brief(step, 80)} (a dropped range is "
                              "NaN, never None)")
        row = arr.astype(np.float32).tolist()
        if len(row) != self.n_channels:
            raise ConfigError(f"step: expected {self.n_channels} values ({self.channels}), "
                              f"got {len(row)}")
        row = clean_step(row, self.max_range, "step", self.channels,
                         2 if self.stats.command else 0)
        if self.frame is not None:  # the robot's mission frame -> the training one
            row[0], row[1], row[2] = self.frame.pose(row[0], row[1], row[2])
        return row

    def reload(self, monitor: str | Path | torch.jit.ScriptModule | torch.nn.Module) -> None:
        """Swap in another monitor (a retrained one, say) without a gap in the alerts: the
        new one is loaded and checked first (a navfail monitor reading the same channels
        over the same window and range), the buffered steps are fed to it, and only then
        does it replace this one. A file that fails any check raises
        :class:`~navfail.checks.ConfigError` and this monitor runs on unchanged.

        The monitor a ``StreamingMonitor`` runs is the one read when it was made or last
        reloaded: replacing or deleting its file changes nothing until ``reload``."""
        fresh = StreamingMonitor(monitor)
        if self.frame is not None:  # the same mission, in the new monitor's training frame
            fresh.frame = MissionFrame(self.frame.start, self.frame.goal,
                                       *(fresh.training_mission or ((0, 0), (1, 0))))
        for name in ("channels", "window", "max_range"):
            if getattr(fresh, name) != getattr(self, name):
                raise ConfigError(f"reload: the new monitor's {name} {getattr(fresh, name)!r} "
                                  f"differs from the running one's {getattr(self, name)!r}; "
                                  "start a new StreamingMonitor for it")
        buffered = (self.ring[self.window - self.filled:].tolist() if self.use_raw
                    else [list(r) for r in self.stats.buffered()])
        out = None
        for row in buffered:
            out = fresh.push(row)
        if out is not None and out.ready and not 0.0 <= out.probability <= 1.0:
            raise ConfigError(f"reload: the new monitor answers {out.probability} on the "
                              "buffered window")
        self.__dict__.update(fresh.__dict__)

    def steps_needed(self) -> int:
        """How many more ``push`` calls before the first prediction."""
        return self.ready_after - self.filled if self.use_raw else self.stats.steps_needed()

    def reset(self) -> None:
        """Forget the buffered steps (start of a new episode)."""
        self.ring[:] = 0.0
        self.filled = 0
        self.stats.reset()


def _sigmoid(z: float) -> float:
    if z != z:
        return z
    if z >= 0:
        return 1.0 / (1.0 + math.exp(-z))
    e = math.exp(z)
    return e / (1.0 + e)
