"""Replay a log through an exported monitor, tick by tick: what it would have said.

:func:`replay_log` feeds every episode of an :class:`~navfail.data.logs.EpisodeLog`
to a :class:`~navfail.monitor.streaming.StreamingMonitor` one control tick at a
time (the monitor's own input rules apply: a NaN pose is an error, a dropped range
is no echo), after moving each episode into the monitor's mission frame
(:func:`navfail.data.logs.in_frame`). The result has one row per tick: the
probability, the alert, whether a whole window had been seen, the tick's label and
the monitor's training target (a failure at the tick or within its horizon ahead).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from navfail import labels
from navfail.checks import ConfigError
from navfail.data.logs import EpisodeLog, LabelThresholds, Mission, in_frame, label_log
from navfail.monitor.streaming import StreamingMonitor
from navfail.windows import worst_level_ahead

#: The columns of ``alerts.csv``.
ALERT_FIELDS = ("episode", "t", "probability", "alert", "ready", "severity", "label", "target")


@dataclass
class Replay:
    """Per tick of the log, in the log's row order."""

    episode: list  # the episode id of each tick
    t: np.ndarray
    probability: np.ndarray  # NaN until the window is full
    alert: np.ndarray
    ready: np.ndarray
    severity: np.ndarray  # the tick's own label (0 normal .. 3 collision)
    target: np.ndarray  # a failure at the tick or within the horizon (the training target)

    def rows(self) -> list[dict]:
        """``alerts.csv`` rows."""
        return [{"episode": e, "t": f"{t:.6f}",
                 "probability": "" if not r else f"{p:.6f}", "alert": int(a), "ready": int(r),
                 "severity": int(s), "label": labels.SEVERITY_NAMES[int(s)],
                 "target": int(g)}
                for e, t, p, a, r, s, g in zip(self.episode, self.t, self.probability,
                                                self.alert, self.ready, self.severity,
                                                self.target, strict=True)]


def check_compatible(meta: dict, log: EpisodeLog, where: str = "log") -> None:
    """The log must feed what the monitor reads: its beams, tick and range."""
    fc = meta.get("feature_config") or {}
    n = log.readings.shape[1]
    if int(fc.get("n_sensors", n)) != n:
        raise ConfigError(f"{where}: {n} range readings per tick, the monitor reads "
                          f"{fc.get('n_sensors')} (monitor beams "
                          f"{meta.get('beam_angles_deg')}, log beams "
                          f"{list(log.beam_angles_deg)})")
    angles = meta.get("beam_angles_deg")
    if angles is not None and not np.allclose(angles, log.beam_angles_deg):
        raise ConfigError(f"{where}: beam angles {list(log.beam_angles_deg)} differ from the "
                          f"monitor's {angles}")
    if "dt" in fc and not np.isclose(float(fc["dt"]), log.dt):
        raise ConfigError(f"{where}: tick dt = {log.dt} s, the monitor was trained at "
                          f"{fc['dt']} s")
    if "max_range" in fc and not np.isclose(float(fc["max_range"]), log.max_range):
        raise ConfigError(f"{where}: max_range {log.max_range} m, the monitor's is "
                          f"{fc['max_range']} m")
    if fc.get("clearance") and "clearance_reading" not in log.columns:
        raise ConfigError(f"{where}: the monitor reads a clearance channel; the log has no "
                          "'clearance_reading' column")


def monitor_rows(monitor_meta: dict, log: EpisodeLog, k: int) -> np.ndarray:
    """Episode ``k``'s ticks in the monitor's channel order and mission frame, float64."""
    fc = monitor_meta["feature_config"]
    ref = Mission(tuple(fc["start"]), tuple(fc["goal"]))
    rows = log.episode_rows(k)
    f = in_frame(log, k, ref)
    cols = [f["x"], f["y"], f["theta"], log.columns["v"][rows], log.columns["omega"][rows]]
    out = np.column_stack([*cols, log.readings[rows]])
    if fc.get("clearance"):
        out = np.column_stack([out, log.columns["clearance_reading"][rows]])
    return out


def replay_log(monitor: torch.jit.ScriptModule | torch.nn.Module, log: EpisodeLog,
               thresholds: LabelThresholds | None = None) -> Replay:
    """Every tick of ``log`` through ``monitor`` (reset at each episode start)."""
    stream = StreamingMonitor(monitor)
    meta = stream.metadata
    check_compatible(meta, log)
    horizon = int(meta.get("horizon") or 0)
    # the labels are always derived again under the given rule (a stored `severity` column
    # is the producer's, for inspection), as training does
    sev = label_log(log, thresholds or LabelThresholds())
    n = log.n_ticks
    prob = np.full(n, np.nan)
    alert = np.zeros(n, dtype=bool)
    ready = np.zeros(n, dtype=bool)
    for k in range(log.n_episodes):
        rows = log.episode_rows(k)
        stream.reset()
        for i, row in enumerate(monitor_rows(meta, log, k).tolist()):
            out = stream.push(row)
            j = rows.start + i
            prob[j], alert[j], ready[j] = out.probability, out.alert, out.ready
    # the training target of a window ending at tick i: the worst level at ticks
    # i .. i + horizon of its episode (navfail.windows, the same function)
    target = worst_level_ahead(sev, log.offsets, horizon) > 0
    ids = [e for e, m in zip(log.ids, log.lengths, strict=True) for _ in range(int(m))]
    return Replay(ids, log.columns["t"].copy(), prob, alert, ready, sev, target)


def summary(rep: Replay, log: EpisodeLog) -> dict:
    """Per episode and overall: ticks scored, alert share, failures ahead caught."""
    def stats(sl: slice) -> dict:
        r, a, g = rep.ready[sl], rep.alert[sl], rep.target[sl]
        scored = int(r.sum())
        return {"ticks": int(sl.stop - sl.start), "scored": scored,
                "alert_share": float(a[r].mean()) if scored else None,
                "failure_ahead_ticks": int((g & r).sum()),
                "caught_share": float(a[g & r].mean()) if (g & r).any() else None,
                "false_alarm_share": float(a[r & ~g].mean()) if (r & ~g).any() else None,
                "collision_ticks": int((rep.severity[sl] == labels.COLLISION).sum()),
                "near_miss_ticks": int((rep.severity[sl] == labels.NEAR_MISS).sum())}

    per = {str(e): stats(log.episode_rows(k)) for k, e in enumerate(log.ids)}
    return {"episodes": log.n_episodes, "overall": stats(slice(0, log.n_ticks)),
            "per_episode": per}

