"""A few closed-loop episodes as ROS 2 bags (MCAP), to watch in Foxglove: the robot's
pose and velocities (``/odom``), its range beams (``/scan``), the monitor's risk and
alert (``/navfail/risk``, ``/navfail/alert``), one bag per condition."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from navfail.sim.scenarios import SimConfig
from study.closed_loop.lockstep import (
    AlertSource,
    Condition,
    Policy,
    Tick,
    run_conditions,
)

TOPICS = {"/odom": "nav_msgs/msg/Odometry", "/scan": "sensor_msgs/msg/LaserScan"}


def slug(name: str) -> str:
    """A folder name for a condition, e.g. ``rule_ttc_FPR_0.05__fallback``."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("_")


def write_examples(folder: Path, cfg: SimConfig, seed: int, n_episodes: int,
                   source: AlertSource, policy: Policy, gap_s: float = 5.0) -> Path:
    """Episodes ``0 .. n_episodes-1`` of ``(cfg, seed)`` under ``source`` and ``policy``
    as one bag at ``folder``, one after the other in time (``gap_s`` apart)."""
    from navfail.report.mcap import RISK_TOPICS, McapBag, write_risk, write_state

    dt = float(cfg.world.dt)
    span = int(cfg.world.max_steps) * dt + gap_s
    angles = cfg.sensor_angles()
    max_range = float(cfg.sensors.max_range)
    bag = McapBag(folder, TOPICS | RISK_TOPICS)

    def record(tick: Tick, active: np.ndarray) -> None:
        t_in = (tick.count - 1) * dt
        for e in np.flatnonzero(active):
            t = int(tick.venv.episodes[e]) * span + t_in
            write_state(bag, t, tick.rows[e], angles, max_range)
            if tick.ready[e]:
                write_risk(bag, t, float(tick.prob[e]), bool(tick.responding[e]))

    try:
        run_conditions(cfg, seed, n_episodes, [Condition(source)], policy, on_tick=record)
    except BaseException:
        bag.close(keep=False)
        raise
    return bag.close()
