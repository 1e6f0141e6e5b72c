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

import csv
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from navfail import labels
from navfail.checks import ConfigError, check_path
from navfail.data.bags import (
    BagImport,
    bag_paths,
    import_bag_log,
    import_differences,
    label_source,
)
from navfail.data.logs import (
    EpisodeLog,
    Labels,
    Mission,
    check_same_layout,
    in_frame,
    label_log,
    log_files,
    read_log,
)
from navfail.files import atomic_write, write_json
from navfail.monitor.meta import MonitorMeta
from navfail.monitor.streaming import StreamingMonitor
from navfail.windows import previous_commands, worst_level_ahead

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


def check_compatible(meta: MonitorMeta, log: EpisodeLog, where: str = "log") -> None:
    """The log must feed what the monitor reads: its beams, tick and range."""
    fc = meta.feature_config
    n = log.readings.shape[1]
    if int(fc["n_sensors"]) != n:
        raise ConfigError(f"{where}: {n} range readings per tick, the monitor reads "
                          f"{fc['n_sensors']} (monitor beams "
                          f"{list(meta.beam_angles_deg)}, log beams "
                          f"{list(log.beam_angles_deg)})")
    if not np.allclose(meta.beam_angles_deg, log.beam_angles_deg):
        raise ConfigError(f"{where}: beam angles {list(log.beam_angles_deg)} differ from the "
                          f"monitor's {list(meta.beam_angles_deg)}")
    if not np.isclose(float(fc["dt"]), log.dt):
        raise ConfigError(f"{where}: tick dt = {log.dt} s, the monitor was trained at "
                          f"{fc['dt']} s")
    if not np.isclose(float(fc["max_range"]), log.max_range):
        raise ConfigError(f"{where}: max_range {log.max_range} m, the monitor's is "
                          f"{fc['max_range']} m")
    if fc["clearance"] and "clearance_reading" not in log.columns:
        raise ConfigError(f"{where}: the monitor reads a clearance channel; the log has no "
                          "'clearance_reading' column (a bag's clearance topic is the label "
                          "source, not a reading). Replay it with a monitor of the beams "
                          "alone: trained with data.sensing=sensed on the simulator, or "
                          "data=logs data.clearance_channel=false on your logs")
    if fc.get("command") and not {"v_cmd", "omega_cmd"} <= set(log.columns):
        raise ConfigError(f"{where}: the monitor reads the commands sent (cmd_v, cmd_omega); "
                          "the log has no 'v_cmd' and 'omega_cmd' columns (from a bag: its "
                          "bag.topics.cmd topic). Replay it with a monitor trained without "
                          "data.windows.command")


def monitor_rows(meta: MonitorMeta, log: EpisodeLog, k: int) -> np.ndarray:
    """Episode ``k``'s ticks in the monitor's channel order and mission frame, float64."""
    fc = meta.feature_config
    ref = Mission(tuple(fc["start"]), tuple(fc["goal"]))
    rows = log.episode_rows(k)
    f = in_frame(log, k, ref)
    cols = [f["x"], f["y"], f["theta"], log.columns["v"][rows], log.columns["omega"][rows]]
    out = np.column_stack([*cols, log.readings[rows]])
    if fc["clearance"]:
        out = np.column_stack([out, log.columns["clearance_reading"][rows]])
    if fc.get("command"):  # the command logged a tick before, as in training
        out = np.column_stack([out, previous_commands(log.columns["v_cmd"][rows],
                                                      log.columns["omega_cmd"][rows], [0])])
    return out


def replay_log(monitor: StreamingMonitor | torch.jit.ScriptModule | torch.nn.Module,
               log: EpisodeLog, thresholds: Labels | None = None) -> Replay:
    """Every tick of ``log`` through ``monitor`` (reset at each episode start); a
    :class:`StreamingMonitor` given is reused (a replay of many parts makes one)."""
    stream = monitor if isinstance(monitor, StreamingMonitor) else StreamingMonitor(monitor)
    meta = stream.meta
    check_compatible(meta, log)
    horizon = meta.horizon
    # the labels are always derived again under the given rule (a stored `severity` column
    # is the producer's, for inspection), as training does
    sev = label_log(log, thresholds or Labels())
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


def _stats(rep: Replay, sl: slice) -> dict:
    """Counts of one stretch of ticks (an episode): ticks scored, alerts, failures ahead
    caught, false alarms, events."""
    r, a, g = rep.ready[sl], rep.alert[sl], rep.target[sl]
    return {"ticks": int(sl.stop - sl.start), "scored": int(r.sum()),
            "alerts": int((a & r).sum()), "failure_ahead_ticks": int((g & r).sum()),
            "caught": int((a & g & r).sum()), "other_ticks": int((r & ~g).sum()),
            "false_alarms": int((a & r & ~g).sum()),
            "collision_ticks": int((rep.severity[sl] == labels.COLLISION).sum()),
            "near_miss_ticks": int((rep.severity[sl] == labels.NEAR_MISS).sum())}


def _shares(c: dict) -> dict:
    """The summary of counts :func:`_stats` returns (or their sum): shares of scored
    ticks, None where there is nothing to share."""
    def share(num: str, den: str) -> float | None:
        return c[num] / c[den] if c[den] else None

    return {"ticks": c["ticks"], "scored": c["scored"],
            "alert_share": share("alerts", "scored"),
            "failure_ahead_ticks": c["failure_ahead_ticks"],
            "caught_share": share("caught", "failure_ahead_ticks"),
            "false_alarm_share": share("false_alarms", "other_ticks"),
            "collision_ticks": c["collision_ticks"], "near_miss_ticks": c["near_miss_ticks"]}


class ReplaySummary:
    """Per episode and overall figures of a replay fed one part (a bag, a log file) at a
    time, so that a fleet's logs replay in bounded memory."""

    def __init__(self, window: int) -> None:
        self.window = window
        self.per_episode: dict[str, dict] = {}
        self.where: dict[str, str] = {}
        self.totals: dict[str, int] = {}
        self.longest = 0

    def add(self, rep: Replay, log: EpisodeLog) -> None:
        for k, e in enumerate(log.ids):
            key = str(e)
            where = log.files[k] if log.files else "the log"
            if key in self.per_episode:
                raise ConfigError(f"log: episode {e!r} of {where} also appears in "
                                  f"{self.where[key]}; episode ids must be unique")
            c = _stats(rep, log.episode_rows(k))
            self.per_episode[key], self.where[key] = c, where
            for name, v in c.items():
                self.totals[name] = self.totals.get(name, 0) + v
            self.longest = max(self.longest, c["ticks"])

    @property
    def unscored(self) -> int:
        """Episodes shorter than the monitor's window: no tick of theirs was scored."""
        return sum(c["scored"] == 0 for c in self.per_episode.values())

    def check_scored(self) -> None:
        """Refuse a replay that scored no tick: no episode fills the monitor's window."""
        if not self.totals.get("scored"):
            raise ConfigError(
                f"log: no episode fills the monitor's window of {self.window} ticks (the "
                f"longest of {len(self.per_episode)} has {self.longest}); nothing was scored. "
                "Replay longer episodes, or a monitor trained with a shorter "
                "data.windows.window")

    def result(self) -> dict:
        return {"episodes": len(self.per_episode), "unscored_episodes": self.unscored,
                "window": self.window, "overall": _shares(self.totals),
                "per_episode": {k: _shares(c) for k, c in self.per_episode.items()}}


def log_parts(path: str | Path, bag_settings: BagImport, thresholds: Labels,
              recorded: dict[str, Any] | None = None) -> tuple[int, Iterator[EpisodeLog]]:
    """``(number of parts, the parts)`` of what ``path`` names, read one at a time: each
    Parquet file of a log (or a folder of them), or each bag of a bag (or a folder of
    bags), so a replay holds one part in memory, never the fleet. Bags print their label
    source, and a warning where ``bag_settings`` differ from ``recorded`` (the training
    log's import settings, from the monitor's record)."""
    p = check_path("log", path)
    if p.suffix == ".parquet" or (p.is_dir() and any(p.glob("*.parquet"))):
        files = log_files(p, "log")
        first = read_log(files[0])  # fails fast on a bad first file

        def parquet() -> Iterator[EpisodeLog]:
            yield first
            for f in files[1:]:
                lg = read_log(f)
                check_same_layout(lg, first)
                yield lg

        return len(files), parquet()
    found = bag_paths(p, "log")
    # bags are labelled here, by these settings: say by which, and where they differ
    # from the import the monitor's training log came from
    print(label_source(bag_settings), flush=True)
    if recorded is not None and (diff := import_differences(bag_settings, recorded)):
        print(f"warning: these bag settings differ from the training log's import, so "
              f"labels and channels may differ: {diff}", file=sys.stderr, flush=True)

    def each_bag() -> Iterator[EpisodeLog]:
        empty = []
        for bag in found:
            lg = import_bag_log(bag, bag_settings, thresholds)
            if lg is None:
                empty.append(bag.name)
                continue
            yield lg
        if len(empty) == len(found):
            raise ConfigError(f"log: no episode of at least {bag_settings.min_ticks} ticks "
                              f"with both {bag_settings.topics['odom']} and "
                              f"{bag_settings.topics['scan']} in {path}")

    return len(found), each_bag()


def _write_alerts(bag, rep: Replay) -> None:
    """A replay's scored ticks into ``alerts/``: ``/navfail/risk`` (the probability) and
    ``/navfail/alert``, stamped with the log's times."""
    from navfail.report.mcap import write_risk

    for t, p, a, r in zip(rep.t, rep.probability, rep.alert, rep.ready, strict=True):
        if r:
            write_risk(bag, float(t), float(p), bool(a))


def replay_to_folder(monitor_path: str | Path, log_path: str | Path, bag_settings: BagImport,
                     thresholds: Labels, out: Path, max_figures: int = 20) -> dict:
    """Replay every episode under ``log_path`` through the monitor, one part (bag or log
    file) at a time, writing ``alerts.csv`` (atomically, as it goes), ``replay.json`` and
    a figure for each of the first ``max_figures`` episodes into ``out``; returns what
    ``replay.json`` holds, and the alerts as a ROS 2 bag ``alerts/`` (MCAP storage, for
    Foxglove or ``ros2 bag play``; :class:`navfail.report.mcap.McapBag`). A replay that
    scores no tick is refused and writes nothing."""
    from navfail.report.figures import replay_episode
    from navfail.report.mcap import RISK_TOPICS, McapBag

    # a TorchScript monitor, or a tree monitor's ONNX file
    monitor = StreamingMonitor(monitor_path)
    threshold = monitor.threshold
    n_parts, parts = log_parts(log_path, bag_settings, thresholds,
                               monitor.meta.bag_import)
    summ = ReplaySummary(monitor.ready_after)
    kept: list[tuple] = []  # the figures' data, drawn once the replay has succeeded
    out.mkdir(parents=True, exist_ok=True)
    bag = McapBag(out / "alerts", RISK_TOPICS)

    def write(tmp: Path) -> None:
        with open(tmp, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(ALERT_FIELDS))
            w.writeheader()
            for log in parts:
                rep = replay_log(monitor, log, thresholds)
                summ.add(rep, log)
                w.writerows(rep.rows())
                _write_alerts(bag, rep)
                for k in range(log.n_episodes):
                    if len(kept) >= max_figures:
                        break
                    rows, m = log.episode_rows(k), log.missions[k]
                    kept.append((log.ids[k], log.columns["x"][rows].copy(),
                                 log.columns["y"][rows].copy(), rep.probability[rows].copy(),
                                 rep.alert[rows].copy(), rep.severity[rows].copy(), m))
        summ.check_scored()

    try:
        atomic_write(out / "alerts.csv", write)
    except BaseException:
        bag.close(keep=False)
        raise
    bag.close(keep=True)
    for eid, x, y, p, a, sev, m in kept:
        name = str(eid).replace("/", "_")
        replay_episode(x, y, p, a, sev, f"{eid} ({Path(monitor_path).name})",
                       out / "figures" / f"{name}.png", start=m.start, goal=m.goal,
                       reference=m.path, threshold=threshold)
    result = {"monitor": str(monitor_path), "log": str(log_path), "parts": n_parts,
              **summ.result()}
    write_json(out / "replay.json", result)
    return result
