"""What a condition responds to in the loop: the states in which it has the response on.

For each responding tick of each episode, three facts of the state the robot is in:
whether the nominal controller, driving on from there, would meet a near-miss or worse
(or a collision) within the horizon (the oracle's lookahead: a response where it would
not is one the state did not need), whether the true clearance is opening (larger than a
tick before), and the true clearance itself. Set side by side for a learned monitor and a
hand rule, they say what the rule sees that the monitor misses.

:func:`counterfactual_rates` labels every running tick the same way (positive when the
nominal controller would meet any failure within the horizon: the monitors' training
target), so a monitor's share of time on splits into the states that needed a response
and those that did not: its false-alarm and detection rates in the loop.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from navfail import labels
from navfail.sim.scenarios import SimConfig
from study.closed_loop.lockstep import (
    AlertSource,
    Condition,
    Outcome,
    Policy,
    Tick,
    drive_threads,
    run_conditions,
)


def responding_states(cfg: SimConfig, seed: int, n_episodes: int,
                      sources: list[AlertSource], policy: Policy, horizon: int,
                      threads: int = 1) -> list[dict[str, Any]]:
    """Episodes ``0 .. n_episodes-1`` of ``(cfg, seed)`` under each source (one lockstep
    run); per source, its responding ticks and the shares of them in which no near-miss
    or worse (no collision) lay ahead of the nominal controller, in which the clearance
    was opening, and the median true clearance (m)."""
    k = len(sources)
    ticks = np.zeros(k)
    needless = np.zeros((k, 2))  # no near-miss or worse ahead; no collision ahead
    opening = np.zeros(k)
    clearances: list[list[np.ndarray]] = [[] for _ in range(k)]
    state: dict[str, np.ndarray] = {}

    def record(tick: Tick, active: np.ndarray) -> None:
        venv = tick.venv
        now = venv.d_obs.copy()
        before = state.get("clearance", now)
        on = tick.responding & active
        if on.any():
            ahead = venv.lookahead(horizon, on)
            for j in range(k):
                rows = np.flatnonzero(on[j * n_episodes:(j + 1) * n_episodes]) + j * n_episodes
                if not len(rows):
                    continue
                ticks[j] += len(rows)
                needless[j, 0] += np.sum(ahead[rows] < labels.NEAR_MISS)
                needless[j, 1] += np.sum(ahead[rows] < labels.COLLISION)
                opening[j] += np.sum(now[rows] > before[rows])
                clearances[j].append(now[rows])
        state["clearance"] = now

    with drive_threads(threads):
        run_conditions(cfg, seed, n_episodes, [Condition(s) for s in sources], policy,
                       on_tick=record)
    out = []
    for j, src in enumerate(sources):
        n = ticks[j] if ticks[j] else float("nan")  # no responding tick: no share
        c = np.concatenate(clearances[j]) if clearances[j] else np.zeros(0)
        out.append({"name": src.name, "responding_ticks": int(ticks[j]),
                    "no_near_miss_ahead": float(needless[j, 0] / n),
                    "no_collision_ahead": float(needless[j, 1] / n),
                    "clearance_opening": float(opening[j] / n),
                    "median_clearance_m": float(np.median(c)) if len(c) else float("nan")})
    return out


def counterfactual_rates(cfg: SimConfig, seed: int, n_episodes: int,
                         conditions: list[Condition], policy: Policy, horizon: int,
                         min_level: int = labels.PATH_DEVIATION, alerts: bool = False
                         ) -> tuple[list[Outcome], list[dict[str, float]]]:
    """:func:`~study.closed_loop.lockstep.run_conditions`, and per condition
    the counterfactual labels of the states it drove through: each running tick is
    positive when the nominal controller, driving on from that state, would meet a
    failure of level ``min_level`` or worse (1: any) within ``horizon`` steps (the
    oracle's lookahead). Per condition: its running ticks, the share of them positive,
    the share of the negative ones in which the response was on (``in_loop_fpr``) and
    of the positive ones (``in_loop_tpr``); ``alerts``: the alert, not the response,
    counts (for a shadow: a monitor recording beside a response of speed x1)."""
    k = len(conditions)
    counts = np.zeros((k, 4))  # ticks, positive, responding on negative, on positive

    def record(tick: Tick, active: np.ndarray) -> None:
        pos = tick.venv.lookahead(horizon, active) >= min_level
        on = (tick.alerting if alerts else tick.responding) & active
        for j in range(k):
            s = slice(j * n_episodes, (j + 1) * n_episodes)
            a, p, o = active[s], pos[s], on[s]
            counts[j] += (a.sum(), (p & a).sum(), (o & ~p).sum(), (o & p).sum())

    outs = run_conditions(cfg, seed, n_episodes, conditions, policy, on_tick=record)
    rates = []
    for ticks, positive, false_on, true_on in counts:
        rates.append({"ticks": float(ticks), "positive_share": positive / max(ticks, 1.0),
                      "in_loop_fpr": false_on / max(ticks - positive, 1.0),
                      "in_loop_tpr": true_on / max(positive, 1.0)})
    return outs, rates
