"""On-policy retraining, in the spirit of DAgger: the closed-loop shift, measured and fed back.

A monitor that changes the robot's path sees states its training windows never held.
Round ``r`` deploys round ``r - 1``'s monitor with its response in the lockstep loop on
training-seed episodes and records, every ``stride`` ticks, each running episode's last
window of raw rows. Each visited state gets the label of what would happen if the
robot did not intervene: the worst severity the nominal controller would meet from that
state within the horizon (the oracle's machinery,
:meth:`~study.closed_loop.vector_env.VectorNavigation.lookahead`). Those windows join the
training table as new episodes, the monitor is trained again and its threshold frozen
again on calibration episodes drawn the same way (a share of all training episodes, the
on-policy ones included).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from navfail import labels
from navfail.data.table import FeatureTable, concatenate_tables, table_from_windows
from navfail.features import FeatureExtractor
from navfail.sim.scenarios import SimConfig
from navfail.windows import WindowSet, window_context
from study.closed_loop.lockstep import (
    AlertSource,
    Condition,
    Policy,
    Tick,
    run_conditions,
)


@dataclass
class OnPolicyWindows:
    """What one collection round recorded (a :class:`~navfail.windows.WindowSet`'s
    fields) and the share of time the response was on."""

    windows: WindowSet
    responding: float


def collect(cfg: SimConfig, seed: int, n_episodes: int, source: AlertSource,
            policy: Policy, horizon: int, stride: int = 3, window: int = 10,
            history: int = 0, command: bool = False) -> OnPolicyWindows:
    """Drive episodes ``0 .. n_episodes-1`` of ``(cfg, seed)`` with ``source`` and its
    response, and label every ``stride``-th window of each running episode
    counterfactually (the nominal controller's worst severity within ``horizon``).
    ``history`` and ``command`` shape the windows as :func:`navfail.windows.make_windows`
    does (a history from before the start repeats the first row)."""
    raws, levels, eps, lay, conf = [], [], [], [], []
    names = cfg.configuration_names
    steps = max(int(window), int(history))
    ring: list[np.ndarray] = []  # slot t % steps holds tick t's rows

    def record(tick: Tick, active: np.ndarray) -> None:
        if not ring:  # the first rows stand for the history before them
            ring.append(np.repeat(tick.rows[None].astype(np.float32), steps, axis=0))
        ring[0][(tick.count - 1) % steps] = tick.rows
        rows = np.flatnonzero(active)
        if tick.count < window or (tick.count - window) % stride or not len(rows):
            return
        order = (tick.count + np.arange(steps)) % steps  # oldest first
        mask = np.zeros(tick.venv.n, dtype=bool)
        mask[rows] = True
        ahead = tick.venv.lookahead(horizon, mask)[rows]
        raws.append(ring[0][order][:, rows].transpose(1, 0, 2))
        levels.append(np.maximum(ahead, 0))
        eps.append(tick.venv.episodes[rows])
        lay.append(tick.venv.layout[rows])
        conf.append(np.array([names.index(tick.venv.configurations[i]) for i in rows]))

    out = run_conditions(cfg, seed, n_episodes, [Condition(source)], policy,
                         on_tick=record, command_channels=command)[0]
    lv = np.concatenate(levels).astype(np.int8)
    raw = np.concatenate(raws).astype(np.float32)
    n_beams = len(cfg.sensors.angles_deg)
    V, U_raw, P = window_context(raw[:, -1, 3], raw[:, -1, 5:5 + n_beams],
                                 raw[:, -1, 5 + n_beams] if cfg.sensing == "paper" else None,
                                 float(cfg.robot.v_max), float(cfg.sensors.max_range))
    ws = WindowSet(
        raw=raw, target=(lv > 0).astype(np.int8), severity=lv,
        cost=labels.cost_of(lv, cfg.labels.cost_ratio),
        episode=np.concatenate(eps).astype(np.int32),
        end_row=np.arange(len(lv), dtype=np.int64),
        V=V, U_raw=U_raw, P=P,
        configuration=np.concatenate(conf).astype(np.int8),
        layout=np.concatenate(lay).astype(np.int32))
    moves = max(float((out.steps - 1).sum()), 1.0)
    return OnPolicyWindows(ws, float(out.slowed.sum() / moves))


def add_windows(table: FeatureTable, ws: WindowSet) -> FeatureTable:
    """``table`` with the on-policy windows ``ws`` appended as new episodes (group ids
    past every existing one; the same extractor and cost levels)."""
    fx = FeatureExtractor(**table.info["feature_config"])
    new = table_from_windows(ws, fx, n_normal=None, seed=0, info={}, levels=table.levels,
                             layout=table.layout is not None)
    info = {**table.info, "on_policy_windows": int(table.info.get("on_policy_windows", 0))
            + len(new)}
    return concatenate_tables([table, new], info)
