"""The closed loop in lockstep: every episode of a condition advances one tick per call.

A *condition* is an alert source (no monitor, a clearance rule, a learned monitor
at a frozen threshold, or the privileged oracle) plus a response
:class:`Policy`. :func:`run_lockstep` drives the episodes of
:class:`~navfail.sim.vector_env.VectorNavigation` together and scores all of
them with one batched monitor call per tick; for the same seeds it reproduces
the step-by-step loop of :func:`navfail.experiments.closed_loop.step_loop.run_episode`
(tested), about 60x faster (``python -m benchmarks closed_loop``). A feature monitor is
scored from :class:`~navfail.monitor.incremental.BatchWindowStatistics` and its own
network; a raw-window monitor with one batched TorchScript call per tick.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import torch

from navfail import labels
from navfail.checks import ConfigError, check_int, check_number, check_threshold
from navfail.monitor.incremental import (
    BatchWindowStatistics,
    extractor_settings,
)
from navfail.sim.scenarios import SimConfig
from navfail.sim.vector_env import VectorNavigation

POLICIES = ("scale", "stop_rotate", "graded", "fallback")


@dataclass(frozen=True)
class Policy:
    """How the robot responds to its monitor.

    ``scale``: commanded speed times ``speed_scale`` while the alert is on;
    ``stop_rotate``: speed 0 (turning as commanded) while it is on; ``graded``:
    speed times ``1 - (1 - speed_scale) * min(p / threshold, 1)`` for the predicted
    probability ``p`` (smooth, no alert state; learned monitors only); ``fallback``:
    while it is on, the commands of the primary study's controller (unbounded
    repulsion, full vortex, braking from 2.25 m to a stop at 0.3 m: ``SimConfig()``'s
    controller, nominal gains) replace the robot's own, a change of path rather than
    of speed (``speed_scale`` unused). The alert
    comes on after ``on_ticks`` consecutive ticks above the threshold and goes
    off after ``off_ticks`` consecutive ticks below it (debounce; 1 and 1: none).
    """

    mode: str = "scale"
    speed_scale: float = 0.3
    on_ticks: int = 1
    off_ticks: int = 1

    def __post_init__(self) -> None:
        if self.mode not in POLICIES:
            raise ConfigError(f"policy.mode: unknown {self.mode!r}; allowed: "
                             f"{', '.join(POLICIES)}")
        check_number("policy.speed_scale", self.speed_scale, 0.0, 1.0)
        for name in ("on_ticks", "off_ticks"):
            check_int(f"policy.{name}", getattr(self, name), low=1)

    @property
    def label(self) -> str:
        deb = "" if (self.on_ticks, self.off_ticks) == (1, 1) else \
            f", debounce {self.on_ticks}/{self.off_ticks}"
        speed = "" if self.mode in ("stop_rotate", "fallback") else f" x{self.speed_scale:g}"
        return f"{self.mode}{speed}{deb}"


class AlertSource:
    """Per tick: which running episodes are above threshold, and a probability."""

    kind = "none"
    name = "no monitor"

    def reset(self, venv: VectorNavigation) -> None:
        self.n = venv.n

    def observe(self, venv: VectorNavigation, rows: np.ndarray, active: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
        """``(above, probability or None, ready)`` for every episode."""
        z = np.zeros(self.n, dtype=bool)
        return z, None, np.ones(self.n, dtype=bool)


class RuleMonitor(AlertSource):
    """Alert while the clearance channel (or, without one, the smallest beam) is below ``d``."""

    kind = "rule"

    def __init__(self, distance: float) -> None:
        if not distance > 0:
            raise ConfigError(f"rule distance: must be > 0, got {distance}")
        self.distance = float(distance)
        self.name = f"rule d={self.distance:g}"

    def observe(self, venv, rows, active):
        near = venv.clearance if venv.clearance_channel else venv.readings.min(axis=1)
        return active & (near < self.distance), None, np.ones(self.n, dtype=bool)


class OracleMonitor(AlertSource):
    """Privileged upper bound: alert exactly when the nominal controller would meet a
    failure of severity level ``min_level`` or worse (1: any failure, the monitors'
    training target; 2: near-miss or collision) within ``horizon`` steps."""

    kind = "oracle"

    def __init__(self, horizon: int = 50, min_level: int = 1) -> None:
        if min_level not in (1, 2, 3):
            raise ConfigError(f"oracle level: must be 1, 2 or 3, got {min_level!r}")
        self.horizon = int(horizon)
        self.min_level = int(min_level)
        what = {1: "any failure", 2: "near-miss or worse", 3: "collision"}[self.min_level]
        self.name = f"oracle ({what}, h={self.horizon})"

    def observe(self, venv, rows, active):
        return (active & (venv.lookahead(self.horizon) >= self.min_level), None,
                np.ones(self.n, dtype=bool))


class LearnedMonitor(AlertSource):
    """A (scripted) navfail monitor at a frozen threshold, fed one row per tick."""

    kind = "learned"

    def __init__(self, monitor: torch.nn.Module, threshold: float, name: str) -> None:
        self.monitor = monitor
        self.threshold = check_threshold(threshold)
        self.window = int(monitor.window)  # the monitor's own window, never a default
        self.name = name

    def reset(self, venv):
        super().reset(venv)
        m = self.monitor
        # a feature monitor: its window features are updated per tick for all episodes
        # at once (BatchWindowStatistics, as the streaming monitor does for one) and its
        # own network scores them; a raw-window monitor (1D-conv): one batched call a tick
        self.stats = None
        if not m.use_raw:
            self.stats = BatchWindowStatistics(venv.n, **extractor_settings(m))
        self.ring = np.zeros((venv.n, self.window, venv.n_channels), dtype=np.float32)
        self.count = 0

    def observe(self, venv, rows, active):
        # every buffer moves (one contiguous copy, cheaper than a masked one): an episode
        # that has ended is never scored again, so its buffer may hold anything. All
        # episodes start together, so the first full window comes at the same tick.
        prob = np.zeros(self.n)
        if self.stats is not None:
            full = self.stats.push(self.stats.clean(rows))
            ready = active & full
            if full:
                x = torch.from_numpy(self.stats.features().astype(np.float32))
                with torch.no_grad():  # the monitor's own scoring core (fail-safe inside)
                    p = self.monitor.score_inputs(x)
                prob[ready] = p.numpy().astype(np.float64)[ready]
            return ready & (prob >= self.threshold), prob, ready
        self.ring[:, :-1] = self.ring[:, 1:]
        self.ring[:, -1] = rows
        self.count += 1
        ready = active & (self.count >= self.window)
        idx = np.flatnonzero(ready)
        if len(idx):
            batch = self.ring if len(idx) == self.n else self.ring[idx]  # no copy if all
            with torch.no_grad():
                p, _ = self.monitor(torch.from_numpy(batch))
            prob[idx] = p.numpy()
        return ready & (prob >= self.threshold), prob, ready


@dataclass
class Outcome:
    """Per-episode results of one condition."""

    steps: np.ndarray  # states visited, start included (the simulator's timesteps)
    collided: np.ndarray
    reached: np.ndarray
    near_miss_steps: np.ndarray
    slowed: np.ndarray  # ticks responding (slowed, stopped or on the fallback controller;
    # graded: the summed share of the full slow-down)


def run_lockstep(cfg: SimConfig, seed: int, n_episodes: int, source: AlertSource,
                 policy: Policy) -> Outcome:
    """Drive episodes ``0 .. n_episodes-1`` of dataset ``(cfg, seed)`` together."""
    if policy.mode == "graded" and not isinstance(source, LearnedMonitor):
        raise ConfigError("policy.mode: graded needs a learned monitor's probability")
    venv = VectorNavigation(cfg, seed, np.arange(n_episodes))
    g_fallback = (replace(cfg, controller=SimConfig().controller).global_vector()
                  if policy.mode == "fallback" else None)
    rows, cmd = venv.reset()
    source.reset(venv)
    n = venv.n
    steps = np.ones(n, dtype=np.int64)
    near = np.zeros(n, dtype=np.int64)
    slowed = np.zeros(n)
    collided = np.zeros(n, dtype=bool)
    alert = np.zeros(n, dtype=bool)
    up = np.zeros(n, dtype=np.int64)
    down = np.zeros(n, dtype=np.int64)
    s = policy.speed_scale
    while venv.active.any():
        act = venv.active.copy()
        above, prob, ready = source.observe(venv, rows, act)
        factor = np.ones(n)
        if policy.mode == "graded":
            thr = max(source.threshold, 1e-9)
            g = np.where(ready, 1.0 - (1.0 - s) * np.minimum(prob / thr, 1.0), 1.0)
            factor = g
            slowed[act] += (1.0 - g[act]) / max(1.0 - s, 1e-9)
        else:
            up = np.where(above, up + 1, 0)
            down = np.where(above, 0, down + 1)
            alert = np.where(up >= policy.on_ticks, True,
                             np.where(down >= policy.off_ticks, False, alert)) & ready
            on = alert & act
            if g_fallback is not None:
                cmd = np.where(on[:, None], venv.commands_of(g_fallback, on), cmd)
            else:
                factor[on] = s if policy.mode == "scale" else 0.0
            slowed[on] += 1
        sev, _ = venv.step(cmd[:, 0] * factor, cmd[:, 1])
        steps[act] += 1
        near += sev == labels.NEAR_MISS
        collided |= sev == labels.COLLISION
        rows, cmd = venv.rows(), venv.commands()
    return Outcome(steps, collided, venv.terminated & ~collided, near, slowed)


def summarize(out: Outcome, dt: float, n_boot: int = 1000, seed: int = 0) -> dict:
    """Counts, rates and 95 % bootstrap intervals over episodes (contacts, goal rate)."""
    n = len(out.steps)
    reached = out.reached
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0, 7)))
    pick = rng.integers(0, n, size=(n_boot, n))
    contacts = out.collided[pick].sum(axis=1)
    goals = reached[pick].mean(axis=1)
    moves = max(int((out.steps - 1).sum()), 1)
    return {
        "episodes": n,
        "episodes_in_contact": int(out.collided.sum()),
        "episodes_in_contact_ci95": [float(np.percentile(contacts, 2.5)),
                                     float(np.percentile(contacts, 97.5))],
        "goal_rate": float(reached.mean()),
        "goal_rate_ci95": [float(np.percentile(goals, 2.5)), float(np.percentile(goals, 97.5))],
        "mean_time_to_goal_s": float((out.steps[reached] - 1).mean() * dt) if reached.any()
        else float("nan"),
        "slowed_fraction": float(out.slowed.sum() / moves),
        "near_miss_steps": int(out.near_miss_steps.sum()),
        "timesteps": int(out.steps.sum()),
    }


def pareto(records: list[dict]) -> list[bool]:
    """Which records no other record beats on both contacts (fewer) and goal rate (higher)."""
    pts = [(r["episodes_in_contact"], r["goal_rate"]) for r in records]
    out = []
    for c, g in pts:
        dominated = any((c2 <= c and g2 >= g) and (c2 < c or g2 > g) for c2, g2 in pts)
        out.append(not dominated)
    return out
