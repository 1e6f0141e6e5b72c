"""Sliding windows over episodes: raw channels, targets, costs and context.

For a window ending at step ``t`` (paper section 3.1): the raw channels of steps
``t-w+1 .. t``; target ``y = 1`` if any failure occurs in ``[t, t+h]``; cost
``c`` = the cost of the worst severity in that interval (0 for negatives);
context at ``t``: ``V`` (speed / v_max, clipped to [0, 1]), ``U_raw`` (std of the
readings across sensors; scaled to [0, 1] later with training-fold statistics,
:func:`scale_uncertainty`) and ``P = 1 - min(d, d_max) / d_max`` with ``d`` the
minimum reading. Windows never cross episodes.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numba as nb
import numpy as np

from navfail import labels as lab
from navfail.channels import MAX_RANGE, channel_names, channel_units  # noqa: F401  (read here)
from navfail.checks import ConfigError, bounds, from_mapping

#: Channels with the paper's five sensors.
CHANNELS = channel_names()


@dataclass(frozen=True)
class WindowConfig:
    """How episodes become samples (paper sections 3.1, 3.6 and 4.3)."""

    #: timesteps in a window; the features need at least 3
    window: int = dataclasses.field(default=10, metadata=bounds(3))
    stride: int = dataclasses.field(default=3, metadata=bounds(1))
    horizon: int = dataclasses.field(default=50, metadata=bounds(0))
    #: null keeps every normal window; 0 would train on failure windows alone
    n_normal: int | None = dataclasses.field(default=30_000, metadata=bounds(1, optional=True))
    feature_noise_sigma: float = dataclasses.field(default=0.0, metadata=bounds(0.0))
    #: read the commands sent to the base (channels cmd_v, cmd_omega) and add the
    #: command-tracking features (navfail.features.COMMAND_FEATURES)
    command: bool = False
    #: steps of long history (0: none; else at least the window), with its features
    #: (navfail.features.HISTORY_FEATURES); 50 is 5 s at the simulator's 10 Hz
    history: int = dataclasses.field(default=0, metadata=bounds(0))

    def __post_init__(self) -> None:
        if self.history and self.history < self.window:
            raise ConfigError(f"data.windows.history: must be 0 (none) or at least the "
                              f"window ({self.window} steps), got {self.history}")

    @classmethod
    def from_dict(cls, d: dict | None, prefix: str = "data.windows") -> WindowConfig:
        """Validate a mapping; errors name the field and the allowed values."""
        return from_mapping(cls, d, prefix)


@dataclass
class WindowSet:
    """N windows: raw channels ``(N, w, C)`` plus per-window labels and context."""

    raw: np.ndarray  # float32 (N, w, C), channels as CHANNELS
    target: np.ndarray  # int8 (N,)
    severity: np.ndarray  # int8 (N,) worst level in [t, t+h]
    cost: np.ndarray  # float32 (N,)
    episode: np.ndarray  # int32 (N,)
    end_row: np.ndarray  # int64 (N,) row of the window's last step in the Episodes record
    V: np.ndarray  # float32 (N,)
    U_raw: np.ndarray  # float32 (N,) unscaled sensing uncertainty
    P: np.ndarray  # float32 (N,)
    configuration: np.ndarray  # int8 (N,)
    layout: np.ndarray  # int32 (N,) obstacle-map id of the window's episode

    def __len__(self) -> int:
        return len(self.target)

    def subset(self, idx: np.ndarray) -> WindowSet:
        """The windows at ``idx`` (indices or a boolean mask)."""
        return WindowSet(**{f.name: getattr(self, f.name)[idx]
                            for f in dataclasses.fields(self)})

    def arrays(self) -> dict[str, np.ndarray]:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def context(self, u_range: tuple[float, float]) -> np.ndarray:
        """``(N, 3)`` context ``[V, U, P]`` with U min-max scaled by ``u_range``."""
        return context_matrix(self.V, self.U_raw, self.P, u_range)


@nb.njit(cache=True)
def worst_level_ahead(levels: np.ndarray, offsets: np.ndarray, horizon: int) -> np.ndarray:
    """``out[i]`` = max level in rows ``i .. min(i + horizon, episode end)``."""
    out = np.empty_like(levels)
    for e in range(len(offsets) - 1):
        a, b = offsets[e], offsets[e + 1]
        for i in range(a, b):
            m = levels[i]
            for j in range(i + 1, min(i + horizon + 1, b)):
                if levels[j] > m:
                    m = levels[j]
            out[i] = m
    return out


def window_ends(offsets: np.ndarray, window: int, stride: int) -> np.ndarray:
    """Rows at which windows end: per episode ``start + w-1, + stride, ...``."""
    lengths = np.diff(offsets)
    ends = [np.arange(o + window - 1, o + n, stride, dtype=np.int64)
            for o, n in zip(offsets[:-1], lengths, strict=True) if n >= window]
    return np.concatenate(ends) if ends else np.zeros(0, dtype=np.int64)


def previous_commands(v_cmd: np.ndarray, omega_cmd: np.ndarray,
                      starts: np.ndarray) -> np.ndarray:
    """The command channels ``(T, 2)`` of per-tick commands: at each tick the command of
    the tick before, 0 at each episode's first tick (``starts``, the robot at rest)."""
    cmd = np.stack([v_cmd, omega_cmd], axis=1).astype(np.float32)
    out = np.zeros_like(cmd)
    out[1:] = cmd[:-1]
    out[np.asarray(starts, dtype=np.int64)] = 0.0
    return out


def sent_commands(episodes) -> np.ndarray:
    """The command channels of simulated episodes ``(T, 2)``: at each step the last
    command sent before it (:func:`previous_commands` of the controller's commands)."""
    starts = np.asarray(episodes.offsets[:-1], dtype=np.int64)[episodes.lengths > 0]
    return previous_commands(episodes.v_cmd, episodes.omega_cmd, starts)


def make_windows(episodes, levels: np.ndarray, *, window: int = 10, stride: int = 3,
                 horizon: int = 50, cost_ratio: tuple[float, float, float] = lab.DEFAULT_COSTS,
                 v_max: float = 1.5, max_range: float = MAX_RANGE, clearance: bool = False,
                 commands: np.ndarray | None = None, history: int = 0) -> WindowSet:
    """Cut an :class:`~navfail.sim.Episodes` record into labelled windows.

    ``clearance=True`` (sensing ``paper``) appends the clearance channel and takes
    the proximity context P from it instead of the smallest reading. ``commands``
    ``(T, 2)``, the command channels of every step (:func:`sent_commands`), come last.
    ``history`` (0 or at least ``window``): each window holds that many steps, ending
    where the ``window``-step one ends (the same windows and labels); steps before
    the episode's start repeat its first step.

    >>> from navfail.sim import SimConfig, simulate
    >>> from navfail.data.simulated import label_episodes
    >>> cfg = SimConfig.from_dict({"n_episodes": 2})
    >>> ep = simulate(cfg, 0)
    >>> ws = make_windows(ep, label_episodes(ep, cfg))
    >>> ws.raw.shape[1:], len(ws) == sum((int(n) - 10) // 3 + 1 for n in ep.lengths)
    ((10, 10), True)
    """
    for name, v in (("window", window), ("stride", stride)):
        if not isinstance(v, int | np.integer) or v < 1:
            raise ConfigError(f"{name}: must be an integer >= 1, got {v!r}")
    if not isinstance(horizon, int | np.integer) or horizon < 0:
        raise ConfigError(f"horizon: must be an integer >= 0, got {horizon!r}")
    levels = np.asarray(levels, dtype=np.int8)
    if levels.shape != (episodes.n_steps,):
        raise ConfigError(f"levels: need one level per timestep ({episodes.n_steps}), "
                         f"got shape {levels.shape}")
    if history and history < window:
        raise ConfigError(f"history: must be 0 (none) or at least the window ({window} "
                          f"steps), got {history}")
    ends = window_ends(episodes.offsets, window, stride)
    ahead = worst_level_ahead(levels, episodes.offsets.astype(np.int64), int(horizon))[ends]
    steps = max(window, int(history))
    rows = ends[:, None] - (steps - 1) + np.arange(steps)[None, :]
    if steps > window:  # a history from before the episode repeats its first step
        offsets = np.asarray(episodes.offsets, dtype=np.int64)
        first = offsets[np.searchsorted(offsets, ends, side="right") - 1]
        rows = np.maximum(rows, first[:, None])
    extra = [episodes.clearance[:, None]] if clearance else []
    if commands is not None:
        commands = np.asarray(commands, dtype=np.float32)
        if commands.shape != (episodes.n_steps, 2):
            raise ConfigError(f"commands: need (cmd_v, cmd_omega) per timestep "
                              f"({episodes.n_steps}, 2), got shape {commands.shape}")
        extra.append(commands)
    per_step = np.concatenate(
        [np.stack([episodes.x, episodes.y, episodes.theta, episodes.v, episodes.omega],
                  axis=1), episodes.readings, *extra], axis=1).astype(np.float32)
    V, U_raw, P = window_context(episodes.v[ends], episodes.readings[ends],
                                 episodes.clearance[ends] if clearance else None, v_max,
                                 max_range)
    return WindowSet(
        raw=per_step[rows],
        target=(ahead > 0).astype(np.int8),
        severity=ahead.astype(np.int8),
        cost=lab.cost_of(ahead, cost_ratio),
        episode=episodes.episode[ends].astype(np.int32),
        end_row=ends,
        V=V,
        U_raw=U_raw,
        P=P,
        configuration=episodes.configuration[ends],
        layout=episodes.layout[episodes.episode[ends]].astype(np.int32),
    )


def window_context(v: np.ndarray, readings: np.ndarray, clearance: np.ndarray | None,
                   v_max: float, max_range: float
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The context ``(V, U_raw, P)`` (float32) of windows from their last step's speed,
    range readings and (sensing ``paper``) clearance: speed over ``v_max`` clipped to
    [0, 1], the readings' std, and proximity ``1 - min(d, max_range) / max_range`` of the
    clearance or, without one, the smallest reading."""
    last = np.asarray(readings).astype(np.float64)
    V = np.clip(v / v_max, 0.0, 1.0)
    d = np.asarray(clearance).astype(np.float64) if clearance is not None else \
        last.min(axis=1)
    P = 1.0 - np.minimum(d, max_range) / max_range
    return V.astype(np.float32), last.std(axis=1).astype(np.float32), P.astype(np.float32)


def scale_uncertainty(u_raw: np.ndarray, u_range: tuple[float, float]) -> np.ndarray:
    """Min-max scale raw uncertainty to [0, 1] with (training-fold) ``(lo, hi)``, clipped."""
    lo, hi = float(u_range[0]), float(u_range[1])
    if not hi > lo:
        return np.zeros_like(np.asarray(u_raw, dtype=np.float32))
    return np.clip((np.asarray(u_raw, dtype=np.float32) - lo) / (hi - lo), 0.0, 1.0)


def context_matrix(V: np.ndarray, U_raw: np.ndarray, P: np.ndarray,
                   u_range: tuple[float, float]) -> np.ndarray:
    """``(N, 3)`` float32 context ``[V, U, P]``, U scaled by a training-fold ``u_range``."""
    return np.stack([V, scale_uncertainty(U_raw, u_range), P], axis=1).astype(np.float32)


def fit_uncertainty_range(u_raw: np.ndarray) -> tuple[float, float]:
    """Training-fold ``(min, max)`` of the raw uncertainty, for :func:`scale_uncertainty`."""
    u = np.asarray(u_raw, dtype=np.float64)
    if u.size == 0:
        raise ConfigError("u_raw: empty training fold, cannot fit the uncertainty scale")
    return float(u.min()), float(u.max())


def subsample_normals(ws: WindowSet, n_normal: int | None, seed: int) -> np.ndarray:
    """Indices kept: every failure window and ``n_normal`` normal ones (sorted).

    Episode-aware: each episode keeps a share of its normal windows proportional
    to its count (largest remainder), chosen at random within the episode, so no
    episode's normal behaviour vanishes and folds stay balanced. ``None`` keeps all.
    """
    idx = np.arange(len(ws))
    normal = idx[ws.target == 0]
    if n_normal is None or n_normal >= len(normal):
        return idx
    if n_normal < 0:
        raise ConfigError(f"n_normal: must be >= 0 or null, got {n_normal}")
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0, 2)))
    eps, inv, counts = np.unique(ws.episode[normal], return_inverse=True, return_counts=True)
    raw = counts * (n_normal / len(normal))
    quota = np.floor(raw).astype(np.int64)
    order = np.lexsort((rng.random(len(eps)), -(raw - quota)))
    quota[order[: n_normal - quota.sum()]] += 1
    # rank the normal windows of each episode in a random order; keep ranks < quota
    key = rng.random(len(normal))
    perm = np.lexsort((key, inv))
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    rank = np.empty(len(normal), dtype=np.int64)
    rank[perm] = np.arange(len(normal)) - np.repeat(start, counts)
    kept = normal[rank < quota[inv]]
    return np.sort(np.concatenate([idx[ws.target == 1], kept]))


def window_counts(ws: WindowSet) -> dict[str, float]:
    """Number of windows and the share of each worst-severity level."""
    s = lab.severity_shares(ws.severity)
    return {"windows": len(ws), "failure": int(ws.target.sum()), **s}
