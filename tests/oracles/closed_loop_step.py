"""Closed loop, one episode and one monitor call at a time: the reference implementation.

The experiments drive all episodes of a condition in lockstep
(:mod:`study.closed_loop.lockstep`); this step-by-step loop is the plain
version they are tested against and benchmarked beside.

Every condition drives the same seeded episodes. When the monitor alerts, the
robot either scales its commanded speed (``mode="scale"``, factor
``speed_scale``) or stops and keeps turning as the controller asks
(``mode="stop_rotate"``) until the alert clears. Without a monitor the episodes
are exactly those of the batch simulator.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from navfail import labels
from navfail.checks import ConfigError, check_number
from navfail.sim.env import NavigationEnv
from navfail.sim.scenarios import SimConfig

MODES = ("scale", "stop_rotate")


class TreeStepMonitor:
    """A tree ensemble fed one timestep at a time (``push`` / ``reset``, as a scripted
    monitor): incremental window features (:class:`~navfail.monitor.incremental.
    WindowStatistics`), the fold's scaler, one ``predict_proba`` call per step. The
    step-by-step reference of :class:`~study.closed_loop.lockstep.TreeMonitor`."""

    def __init__(self, source: Any) -> None:
        from navfail.monitor.incremental import WindowStatistics
        from navfail.monitor.inputs import clean_array

        self.source, self.threshold = source, source.threshold
        self.stats = WindowStatistics(**source.settings)
        self.max_range = float(source.settings["max_range"])
        self._clean = clean_array

    def reset(self) -> None:
        self.stats.reset()

    def push(self, step: torch.Tensor) -> tuple[float, bool, bool]:
        row = self._clean(np.asarray(step, np.float32)[None, :], self.max_range)[0]
        if not self.stats.push(row.tolist()):
            return float("nan"), False, False
        p = float(self.source.probabilities(np.asarray(self.stats.features(),
                                                       np.float32)[None, :])[0])
        return p, p >= self.threshold, True


@dataclass
class EpisodeOutcome:
    steps: int  # states visited (the simulator's timesteps), start included
    collided: bool
    reached_goal: bool
    near_miss_steps: int
    slowed_steps: int


def run_episode(env: NavigationEnv, episode: int, configuration: str,
                monitor: torch.nn.Module | TreeStepMonitor | None, mode: str = "scale",
                speed_scale: float = 0.3) -> EpisodeOutcome:
    """One episode with (or without) a monitor in the loop."""
    env.reset(options={"episode": episode, "configuration": configuration})
    if monitor is not None:
        monitor.reset()
    near = slowed = 0
    steps = 1  # states visited, counting the start, as the batch simulator records them
    collided = reached = False
    while True:
        v_cmd, w_cmd = env.controller_command()
        if monitor is not None:
            _, alert, ready = monitor.push(torch.from_numpy(env.state_vector()))
            if ready and alert:
                slowed += 1
                v_cmd = v_cmd * speed_scale if mode == "scale" else 0.0
        _, _, term, trunc, info = env.step(np.array([v_cmd, w_cmd]))
        steps += 1
        near += info["severity"] == labels.NEAR_MISS
        if info["severity"] == labels.COLLISION:
            collided = True
        if term or trunc:
            reached = term and not collided
            break
    return EpisodeOutcome(steps, collided, reached, near, slowed)


def run_condition(cfg: SimConfig, seed: int, n_episodes: int,
                  monitor: torch.nn.Module | TreeStepMonitor | None, mode: str = "scale",
                  speed_scale: float = 0.3) -> dict[str, float]:
    """Summary over episodes ``0 .. n_episodes-1`` of dataset (cfg, seed)."""
    if mode not in MODES:
        raise ConfigError(f"mode: unknown {mode!r}; allowed: {', '.join(MODES)}")
    check_number("speed_scale", speed_scale, 0.0, 1.0)
    confs = cfg.assign_configurations(seed)
    names = cfg.configuration_names
    env = NavigationEnv(cfg, configuration=names[0], seed=seed)
    outs = [run_episode(env, k, names[confs[k]], monitor, mode, speed_scale)
            for k in range(n_episodes)]
    steps = np.array([o.steps for o in outs])
    reached = np.array([o.reached_goal for o in outs])
    dt = cfg.world.dt
    return {
        "episodes": n_episodes,
        "collisions": int(sum(o.collided for o in outs)),
        "collision_rate": float(np.mean([o.collided for o in outs])),
        "near_miss_steps": int(sum(o.near_miss_steps for o in outs)),
        "goal_rate": float(reached.mean()),
        "mean_time_to_goal_s": float((steps[reached] - 1).mean() * dt) if reached.any()
        else float("nan"),
        # one decision per move: states visited minus the start
        "slowed_fraction": float(sum(o.slowed_steps for o in outs)
                                 / max(int((steps - 1).sum()), 1)),
        "timesteps": int(steps.sum()),
    }
