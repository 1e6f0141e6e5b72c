"""The episode-log schema: its constants, the in-memory :class:`EpisodeLog` and its checks."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from navfail.channels import MOTION_LIMIT
from navfail.checks import ConfigError
from navfail.sim.scenarios import Labels  # noqa: F401  (a log's label rule: the simulator's)

#: The file-metadata key and the schema this module reads and writes.
META_KEY = b"navfail"
FORMAT = "navfail.episode_log"
SCHEMA_VERSION = 1
POSE = ("x", "y", "theta", "v", "omega")
REQUIRED = ("episode", "t", *POSE)
OPTIONAL_FLOAT = ("clearance", "clearance_reading", "v_cmd", "omega_cmd")
#: A tick may be this share of ``dt`` early or late before a log is refused.
TICK_TOLERANCE = 0.1


class LogError(ConfigError):
    """A log that cannot be read as an episode log; the message names the file,
    episode and column."""


@dataclass(frozen=True)
class Mission:
    """Where an episode starts and should end, and its reference path (or ``None``:
    the start-goal line)."""

    start: tuple[float, float]
    goal: tuple[float, float]
    path: np.ndarray | None = None  # (k, 2) polyline, metres


@dataclass
class EpisodeLog:
    """Episodes of one or more log files, rows grouped by episode in time order.

    ``columns`` holds per-tick arrays (float64; ``contact`` bool, ``severity``
    int8), ``readings`` the ``(T, N)`` ranges as logged (NaN / +inf: no echo).
    """

    ids: list  # episode ids, in order of first appearance
    offsets: np.ndarray  # int64 (n + 1,)
    columns: dict[str, np.ndarray]
    readings: np.ndarray
    dt: float
    beam_angles_deg: tuple[float, ...]
    max_range: float
    missions: list[Mission]
    v_max: float | None = None
    source: str = ""
    files: list[str] = field(default_factory=list)  # each episode's file
    #: the bag import's settings (topics, beams, dt ...) where the log came from bags
    bag_import: dict[str, Any] | None = None

    @property
    def n_episodes(self) -> int:
        return len(self.ids)

    @property
    def n_ticks(self) -> int:
        return int(self.offsets[-1])

    @property
    def lengths(self) -> np.ndarray:
        return np.diff(self.offsets)

    def episode_rows(self, k: int) -> slice:
        return slice(int(self.offsets[k]), int(self.offsets[k + 1]))

    def subset(self, episodes: list[int]) -> EpisodeLog:
        """The log of episodes ``episodes`` (indices), in that order."""
        rows = np.concatenate([np.arange(self.offsets[k], self.offsets[k + 1])
                               for k in episodes]) if episodes else np.zeros(0, np.int64)
        lengths = self.lengths[episodes]
        return replace(self, ids=[self.ids[k] for k in episodes],
                       offsets=np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64),
                       columns={c: a[rows] for c, a in self.columns.items()},
                       readings=self.readings[rows],
                       missions=[self.missions[k] for k in episodes],
                       files=[self.files[k] for k in episodes] if self.files else [])

    def metadata(self) -> dict[str, Any]:
        """The file metadata of this log (the ``navfail`` key)."""
        eps = {}
        for eid, m in zip(self.ids, self.missions, strict=True):
            e = {"start": list(m.start), "goal": list(m.goal)}
            if m.path is not None:
                e["path"] = np.asarray(m.path, dtype=float).tolist()
            eps[str(eid)] = e
        out = {"format": FORMAT, "version": SCHEMA_VERSION, "dt": self.dt,
               "beam_angles_deg": list(self.beam_angles_deg), "max_range": self.max_range,
               "v_max": self.v_max, "source": self.source, "episodes": eps}
        return out | ({"bag_import": self.bag_import} if self.bag_import else {})


def validate(log: EpisodeLog, name: str = "log") -> None:
    """The schema's value rules; the first violation is a :class:`LogError` naming the
    file, episode and column."""
    t = log.columns["t"]
    for k, eid in enumerate(log.ids):
        rows = log.episode_rows(k)
        where = f"{log.files[k] if log.files else name}: episode {eid!r}"
        if rows.stop - rows.start < 2:
            raise LogError(f"{where}: {rows.stop - rows.start} tick(s); an episode needs at "
                           "least two")
        for c in ("t", *POSE, *(c for c in OPTIONAL_FLOAT if c in log.columns)):
            a = log.columns[c][rows]
            bad = ~np.isfinite(a)
            if bad.any():
                i = int(np.argmax(bad))
                raise LogError(f"{where}, column {c!r}: {a[i]} at tick {i} (t = "
                               f"{t[rows][i]:.3f} s); values must be finite")
            if c in POSE and not np.abs(a).max() <= MOTION_LIMIT:
                i = int(np.argmax(np.abs(a) > MOTION_LIMIT))
                raise LogError(f"{where}, column {c!r}: {a[i]:g} at tick {i} (t = "
                               f"{t[rows][i]:.3f} s); a pose or velocity must be within "
                               f"+-{MOTION_LIMIT:g}, as the monitor reads it")
        for c in ("clearance", "clearance_reading"):
            if c in log.columns and (log.columns[c][rows] < 0).any():
                i = int(np.argmax(log.columns[c][rows] < 0))
                raise LogError(f"{where}, column {c!r}: negative at tick {i}; a distance "
                               "must be >= 0")
        r = log.readings[rows]
        if (r < 0).any():
            i, j = np.argwhere(r < 0)[0]
            raise LogError(f"{where}, column 'r{j}': {r[i, j]} at tick {i} (t = "
                           f"{t[rows][i]:.3f} s); ranges must be >= 0 (NaN or +inf: no echo)")
        d = np.diff(t[rows])
        if (d <= 0).any():
            i = int(np.argmax(d <= 0))
            what = "duplicate" if d[i] == 0 else "decreasing"
            raise LogError(f"{where}, column 't': {what} time {t[rows][i + 1]:.6f} s after "
                           f"{t[rows][i]:.6f} s (tick {i + 1}); ticks must strictly increase")
        off = np.abs(d - log.dt) > TICK_TOLERANCE * log.dt
        if off.any():
            i = int(np.argmax(off))
            raise LogError(
                f"{where}, column 't': tick {i + 1} comes {d[i]:.4f} s after the one before, "
                f"the log's dt is {log.dt} s (tolerance {TICK_TOLERANCE:.0%}); resample to "
                "a fixed tick first (scripts/import_bag.py does, docs/logs.md), or split the "
                "episode at the gap")
