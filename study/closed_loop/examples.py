"""A few closed-loop episodes as ROS 2 bags (MCAP), to watch in Foxglove: the robot's
pose and velocities (``/odom``), its range beams (``/scan``), the monitor's risk and
alert (``/navfail/risk``, ``/navfail/alert``) and, on request, the obstacles with
moving discs and glass marked (``/navfail/obstacles``), one bag per condition."""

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
                   source: AlertSource, policy: Policy, gap_s: float = 5.0,
                   obstacles: bool = False) -> Path:
    """Episodes ``0 .. n_episodes-1`` of ``(cfg, seed)`` under ``source`` and ``policy``
    as one bag at ``folder``, one after the other in time (``gap_s`` apart);
    ``obstacles``: every tick's obstacles too (moving discs where they are)."""
    from navfail.report.mcap import (
        OBSTACLE_TOPICS,
        RISK_TOPICS,
        McapBag,
        write_obstacles,
        write_risk,
        write_state,
    )
    from navfail.sim import kernels

    dt = float(cfg.world.dt)
    span = int(cfg.world.max_steps) * dt + gap_s
    angles = cfg.sensor_angles()
    max_range = float(cfg.sensors.max_range)
    bag = McapBag(folder, TOPICS | RISK_TOPICS | (OBSTACLE_TOPICS if obstacles else {}))

    def record(tick: Tick, active: np.ndarray) -> None:
        t_in = (tick.count - 1) * dt
        venv = tick.venv
        for e in np.flatnonzero(active):
            t = int(venv.episodes[e]) * span + t_in
            write_state(bag, t, tick.rows[e], angles, max_range)
            if obstacles:  # the discs at this tick (a look-ahead may have moved them on)
                rows = venv.obstacles[e]
                kernels.move_crossers(venv.keys[e], int(venv.t[e]), venv.g, rows,
                                      int(venv.n_obs[e]))
                write_obstacles(bag, t, rows[:venv.n_obs[e]])
            if tick.ready[e]:
                write_risk(bag, t, float(tick.prob[e]), bool(tick.responding[e]))

    try:
        run_conditions(cfg, seed, n_episodes, [Condition(source)], policy, on_tick=record)
    except BaseException:
        bag.close(keep=False)
        raise
    return bag.close()
