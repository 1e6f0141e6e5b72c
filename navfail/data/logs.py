"""Episode logs in Parquet: the format any producer writes and navfail trains on.

The simulator (``scripts/simulate.py export=...``), the ROS bag importer
(``scripts/import_bag.py``) and a user's own code are producers; training, the
Python API and replay read it. Schema version 1 (``docs/logs.md`` has the
full description, units and frames):

- one row per control tick; required columns ``episode`` (int or string), ``t``
  (s, strictly increasing within an episode, one tick = ``dt`` apart), ``x``,
  ``y`` (m, one fixed world frame per episode), ``theta`` (rad, heading in that
  frame), ``v`` (m/s), ``omega`` (rad/s) and the range readings ``r0 ..
  r{N-1}`` (m; NaN or +inf: no echo);
- optional ``clearance`` (m, distance from the robot to the nearest obstacle
  surface: the near-miss and collision label source), ``clearance_reading`` (m,
  a clearance the robot has online: an extra monitor input, as the simulator's
  ``sensing: paper``), ``contact`` (bool: a tick in physical contact is a
  collision), ``v_cmd``, ``omega_cmd`` (commanded controls) and ``severity``
  (int8, the labels the producer derived; recomputed on load);
- file metadata under the key ``navfail`` (JSON): ``format``, ``version``,
  ``dt``, ``beam_angles_deg``, ``max_range`` and optionally ``v_max``, a
  default ``start`` / ``goal`` and per-episode ``episodes: {id: {start, goal,
  path}}`` (``path``: the reference polyline ``[[x, y], ...]``).

Labels follow the project's rule (worst level wins): path deviation from the
reference path (the start-goal *line* when an episode has no ``path``, as the
simulator; else the distance to the polyline), near-miss and collision from
``clearance``, or from the smallest range reading where the log has no
``clearance``, and collision wherever ``contact`` is true.

>>> from navfail.sim import SimConfig, simulate
>>> cfg = SimConfig.from_dict({"n_episodes": 2})
>>> log = log_from_episodes(simulate(cfg, 0), cfg)
>>> log.n_episodes, log.beam_angles_deg
(2, (-90.0, -45.0, 0.0, 45.0, 90.0))
>>> bool((label_log(log, LabelThresholds()) == log.columns["severity"]).all())
True
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from navfail import labels
from navfail.checks import ConfigError, brief, check_number, check_output_path, check_path
from navfail.files import atomic_write
from navfail.monitor.inputs import MOTION_LIMIT, clean_ranges
from navfail.sim.scenarios import Labels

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


#: The label rule's distances (m) and costs: the simulator's own
#: :class:`navfail.sim.scenarios.Labels` (``LabelThresholds.from_dict`` validates a
#: ``labels`` config block the same way).
LabelThresholds = Labels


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
        return {"format": FORMAT, "version": SCHEMA_VERSION, "dt": self.dt,
                "beam_angles_deg": list(self.beam_angles_deg), "max_range": self.max_range,
                "v_max": self.v_max, "source": self.source, "episodes": eps}


# ---------------------------------------------------------------------------- writing


def check_log_target(path: str | Path, overwrite: bool = True, field: str = "out") -> Path:
    """Where a log may be written: a ``.parquet`` name, not an existing file unless
    ``overwrite`` (the scripts check this before any work)."""
    p = Path(path)
    if p.suffix != ".parquet":
        raise ConfigError(f"{field}: {p} must end in .parquet (an episode log, docs/logs.md)")
    if p.exists() and not overwrite:
        raise ConfigError(f"{field}: {p} exists; pass overwrite=true to replace it")
    return check_output_path(field, p)


def write_log(path: str | Path, log: EpisodeLog, overwrite: bool = False) -> Path:
    """Write ``log`` to one Parquet file atomically (a reader never sees half a file)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = check_log_target(path, field="export")  # an existing file: atomic_write's call
    validate(log, str(path))
    n = log.lengths
    ids = log.ids
    if all(isinstance(e, int | np.integer) for e in ids):
        episode = pa.array(np.repeat(np.asarray(ids, dtype=np.int64), n))
    else:
        episode = pa.array(np.repeat(np.asarray([str(e) for e in ids], dtype=object), n),
                           type=pa.string())
    cols: dict[str, Any] = {"episode": episode}
    for c, a in log.columns.items():
        cols[c] = pa.array(a)
    for i in range(log.readings.shape[1]):
        cols[f"r{i}"] = pa.array(log.readings[:, i].astype(np.float64))
    order = ["episode", "t", *POSE, *(f"r{i}" for i in range(log.readings.shape[1]))]
    order += [c for c in cols if c not in order]
    table = pa.table({c: cols[c] for c in order})
    table = table.replace_schema_metadata({META_KEY: json.dumps(log.metadata()).encode()})

    def write(tmp: Path) -> None:
        pq.write_table(table, tmp, compression="zstd", write_page_checksum=True)

    return atomic_write(path, write, overwrite=overwrite)


def log_from_episodes(ep, cfg, source: str = "navfail simulator") -> EpisodeLog:
    """A simulated dataset as an episode log: the simulator as one producer of the format.

    ``clearance`` is the true clearance (the label source), ``clearance_reading`` the
    noisy clearance channel where the config's sensing has one (``paper``), and
    ``severity`` the simulator's own labels. Under ``sensing: sensed`` the simulator
    labels near-misses from what the beams see; the log's rule reads ``clearance``, so
    its labels are the ``paper`` ones (documented in ``docs/logs.md``).
    """
    from navfail.data.simulated import label_episodes

    cols = {"t": ep.step.astype(np.float64) * cfg.world.dt}
    for c in POSE:
        cols[c] = getattr(ep, c).astype(np.float64)
    cols["v_cmd"] = ep.v_cmd.astype(np.float64)
    cols["omega_cmd"] = ep.omega_cmd.astype(np.float64)
    cols["clearance"] = ep.min_distance.astype(np.float64)
    if cfg.sensing == "paper":
        cols["clearance_reading"] = ep.clearance.astype(np.float64)
    cols["contact"] = ep.min_distance < cfg.labels.collision_m
    log = EpisodeLog(
        ids=[int(k) for k in range(ep.n_episodes)], offsets=ep.offsets.astype(np.int64),
        columns=cols, readings=ep.readings.astype(np.float64), dt=float(cfg.world.dt),
        beam_angles_deg=tuple(float(a) for a in cfg.sensors.angles_deg),
        max_range=float(cfg.sensors.max_range),
        missions=[Mission(tuple(cfg.world.start), tuple(cfg.world.goal))] * ep.n_episodes,
        v_max=float(cfg.robot.v_max), source=source)
    log.columns["severity"] = (label_episodes(ep, cfg) if cfg.sensing == "paper"
                               else label_log(log, cfg.labels)).astype(np.int8)
    return log


# ---------------------------------------------------------------------------- reading


def log_files(path: str | Path, field: str = "data.path") -> list[Path]:
    """The Parquet files of ``path`` (a file, or a folder's ``*.parquet`` sorted by name);
    errors name the setting ``field``."""
    p = check_path(field, path)
    if p.is_dir():
        files = sorted(p.glob("*.parquet"))
        if not files:
            raise LogError(f"{field}: {p} holds no .parquet files")
        return files
    if not p.is_file():
        raise LogError(f"{field}: no such file or folder {p}")
    return [p]


def read_log(path: str | Path, field: str = "data.path") -> EpisodeLog:
    """Read and validate one Parquet log, or every ``*.parquet`` file of a folder (one
    episode may not span two files; every file must share dt, beams and range)."""
    logs = [_read_one(f) for f in log_files(path, field)]
    if len(logs) == 1:
        return logs[0]
    first = logs[0]
    seen: dict[str, str] = {}
    for lg in logs:
        check_same_layout(lg, first)
        for eid in lg.ids:
            key = str(eid)
            if key in seen:
                raise LogError(f"{lg.files[0]}: episode {eid!r} also appears in {seen[key]}; "
                               "episode ids must be unique across the files of a dataset")
            seen[key] = lg.files[0]
    cols = {c: np.concatenate([lg.columns[c] for lg in logs])
            for c in first.columns if all(c in lg.columns for lg in logs)}
    lengths = np.concatenate([lg.lengths for lg in logs])
    return replace(first, ids=[e for lg in logs for e in lg.ids],
                   offsets=np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64),
                   columns=cols, readings=np.concatenate([lg.readings for lg in logs]),
                   missions=[m for lg in logs for m in lg.missions],
                   files=[f for lg in logs for f in lg.files],
                   v_max=first.v_max, source=", ".join(sorted({lg.source for lg in logs})))


def check_same_layout(log: EpisodeLog, first: EpisodeLog) -> None:
    """Refuse a log file whose tick or sensor layout differs from the dataset's first."""
    for name in ("dt", "beam_angles_deg", "max_range"):
        if getattr(log, name) != getattr(first, name):
            raise LogError(f"{log.files[0]}: {name} {getattr(log, name)} differs from "
                           f"{first.files[0]}'s {getattr(first, name)}; one dataset needs "
                           "one tick rate and one sensor layout")


def _read_one(path: Path) -> EpisodeLog:
    import pyarrow as pa
    import pyarrow.parquet as pq

    name = str(path)
    try:
        table = pq.read_table(path, page_checksum_verification=True)
    except (pa.ArrowException, OSError) as e:
        raise LogError(f"{name}: not a readable Parquet file ({str(e).splitlines()[0][:160]})"
                       ) from None
    raw_meta = (table.schema.metadata or {}).get(META_KEY)
    if raw_meta is None:
        raise LogError(f"{name}: no 'navfail' metadata, so not a navfail episode log; write "
                       "one with navfail.data.logs.write_log, scripts/simulate.py export=... "
                       "or scripts/import_bag.py (schema: docs/logs.md)")
    try:
        meta = json.loads(raw_meta)
    except ValueError:
        raise LogError(f"{name}: the 'navfail' metadata is not JSON") from None
    if not isinstance(meta, dict):
        raise LogError(f"{name}: the 'navfail' metadata must be a JSON object, got "
                       f"{type(meta).__name__}")
    if meta.get("format") != FORMAT or meta.get("version") != SCHEMA_VERSION:
        raise LogError(f"{name}: metadata format {meta.get('format')!r} version "
                       f"{meta.get('version')!r}; this navfail reads {FORMAT!r} version "
                       f"{SCHEMA_VERSION}")
    names = table.column_names
    missing = [c for c in REQUIRED if c not in names]
    if missing:
        raise LogError(f"{name}: missing required columns {brief(missing)} (required: "
                       f"{', '.join(REQUIRED)}, and r0, r1, ... one per beam angle)")
    angles = meta.get("beam_angles_deg")
    if not isinstance(angles, list) or not all(
            isinstance(a, int | float) and not isinstance(a, bool) for a in angles):
        raise LogError(f"{name}: metadata beam_angles_deg must be a list of angles (degrees), "
                       f"got {brief(angles)}")
    n_beams = len(angles)
    have = sorted(int(c[1:]) for c in names if c.startswith("r") and c[1:].isdigit())
    absent = [f"r{i}" for i in range(n_beams) if f"r{i}" not in names]
    if absent:
        raise LogError(f"{name}: metadata beam_angles_deg lists {n_beams:,} beams, but "
                       f"{len(absent):,} of their range columns are missing ({brief(absent)}); "
                       f"the file has {len(have)} range column(s) "
                       f"{brief([f'r{i}' for i in have])}. The metadata and the columns "
                       "must agree: one r<i> column per beam angle")
    extra_beams = [f"r{i}" for i in have if i >= n_beams]
    if extra_beams:
        raise LogError(f"{name}: range columns {brief(extra_beams)} beyond the {n_beams} beam "
                       "angles in the metadata (beam_angles_deg)")
    if n_beams == 0:
        raise LogError(f"{name}: metadata beam_angles_deg is empty; a log needs at least one "
                       "range reading per tick")
    dt = meta.get("dt")
    max_range = meta.get("max_range")
    for key, v in (("dt", dt), ("max_range", max_range)):
        try:
            check_number(f"metadata {key}", v, 0.0, open_low=True)
        except ConfigError as e:
            raise LogError(f"{name}: {e}") from None
    ep_col = table.column("episode")
    if pa.types.is_integer(ep_col.type):
        ep_values = ep_col.to_numpy()
    elif pa.types.is_string(ep_col.type) or pa.types.is_large_string(ep_col.type):
        ep_values = np.asarray(ep_col.to_pylist(), dtype=object)
        if any(v is None for v in ep_values):
            raise LogError(f"{name}: column 'episode' has empty (null) ids")
    else:
        raise LogError(f"{name}: column 'episode' must be integers or strings, got "
                       f"{ep_col.type}")
    if len(ep_values) == 0:
        raise LogError(f"{name}: no rows")
    # group rows by episode in order of first appearance, keeping each episode's row order
    uniq, first, inverse = np.unique(ep_values, return_index=True, return_inverse=True)
    rank = np.empty(len(uniq), dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(uniq))
    rows = np.argsort(rank[inverse], kind="stable")
    ids = [_plain(v) for v in uniq[np.argsort(first, kind="stable")]]
    counts = np.bincount(rank[inverse], minlength=len(uniq))

    def col(c: str, dtype=np.float64) -> np.ndarray:
        a = table.column(c)
        if a.null_count:
            i = int(np.flatnonzero(np.asarray(a.is_null().to_numpy(zero_copy_only=False)))[0])
            raise LogError(f"{name}: episode {_plain(ep_values[i])!r}, column {c!r}: empty "
                           f"(null) value in file row {i} ({a.null_count} in all)")
        numeric = pa.types.is_integer(a.type) or pa.types.is_floating(a.type) or (
            dtype is not np.float64 and pa.types.is_boolean(a.type))
        if not numeric:
            raise LogError(f"{name}: column {c!r} must be numeric, got {a.type}")
        return np.asarray(a.to_numpy(), dtype=dtype)[rows]

    columns = {c: col(c) for c in ("t", *POSE)}
    for c in OPTIONAL_FLOAT:
        if c in names:
            columns[c] = col(c)
    if "contact" in names:
        if not pa.types.is_boolean(table.column("contact").type):
            raise LogError(f"{name}: column 'contact' must be boolean, got "
                           f"{table.column('contact').type}")
        columns["contact"] = col("contact", bool)
    if "severity" in names:
        columns["severity"] = col("severity", np.int8)
    readings = np.stack([col(f"r{i}") for i in range(n_beams)], axis=1)
    eps_meta = meta.get("episodes")
    eps_meta = {} if eps_meta is None else eps_meta
    if not isinstance(eps_meta, dict) or not all(isinstance(e, dict)
                                                 for e in eps_meta.values()):
        raise LogError(f"{name}: metadata episodes must map each episode id to its mission "
                       f"({{id: {{start, goal, path}}}}), got {brief(meta.get('episodes'))}")
    for key in ("start", "goal"):  # the file's defaults, checked even where unused
        if meta.get(key) is not None:
            _point(name, "the file", key, meta[key])
    missions = [_mission(name, eid, eps_meta.get(str(eid), {}), meta, columns,
                         int(o), int(c))
                for eid, o, c in zip(ids, np.concatenate([[0], np.cumsum(counts)[:-1]]),
                                     counts, strict=True)]
    v_max = meta.get("v_max")
    if v_max is not None:
        try:
            check_number("metadata v_max", v_max, 0.0, open_low=True)
        except ConfigError as e:
            raise LogError(f"{name}: {e}") from None
    log = EpisodeLog(ids=ids, offsets=np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
                     columns=columns, readings=readings, dt=float(dt),
                     beam_angles_deg=tuple(float(a) for a in meta["beam_angles_deg"]),
                     max_range=float(max_range), missions=missions,
                     v_max=float(v_max) if v_max is not None else None,
                     source=str(meta.get("source", "")), files=[name] * len(ids))
    validate(log, name)
    return log


def _plain(v: Any) -> Any:
    return int(v) if isinstance(v, int | np.integer) else str(v)


def _point(name: str, where: str, key: str, v: Any) -> tuple[float, float]:
    """A mission point from the metadata: ``[x, y]``, finite, within the motion limit."""
    if (not isinstance(v, list | tuple) or len(v) != 2
            or not all(isinstance(c, int | float) and not isinstance(c, bool)
                       and math.isfinite(c) and abs(c) <= MOTION_LIMIT for c in v)):
        raise LogError(f"{name}: {where}, metadata {key}: must be [x, y], finite and within "
                       f"+-{MOTION_LIMIT:g} m, got {brief(v)}")
    return float(v[0]), float(v[1])


def _mission(name: str, eid: Any, em: dict, meta: dict, columns: dict, start_row: int,
             count: int) -> Mission:
    """An episode's mission: its own metadata, else the file's default, else (start, goal)
    = (first, last) pose (documented: a log without goals labels deviation from the line
    the robot actually drove between its ends)."""
    def point(key: str, row: int) -> tuple[float, float]:
        v = em.get(key, meta.get(key))
        if v is None:
            return float(columns["x"][row]), float(columns["y"][row])
        return _point(name, f"episode {eid!r}", key, v)

    path = em.get("path")
    if path is not None:
        arr = np.asarray(path, dtype=np.float64) if isinstance(path, list) else None
        if arr is None or arr.ndim != 2 or arr.shape[1] != 2 or len(arr) < 2 or \
                not np.isfinite(arr).all():
            raise LogError(f"{name}: episode {eid!r}, metadata path: must be a polyline "
                           "[[x, y], ...] of at least two finite points")
        path = arr
    start = point("start", start_row) if path is None or "start" in em or "start" in meta \
        else (float(path[0, 0]), float(path[0, 1]))
    goal = point("goal", start_row + count - 1) if path is None or "goal" in em or \
        "goal" in meta else (float(path[-1, 0]), float(path[-1, 1]))
    if start == goal:
        raise LogError(f"{name}: episode {eid!r}: start and goal are both {start}; give the "
                       "episode's goal in the metadata (episodes.<id>.goal)")
    return Mission(start, goal, path)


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


# ---------------------------------------------------------------------------- labels


def _line_distance(x: np.ndarray, y: np.ndarray, a: tuple, b: tuple) -> np.ndarray:
    dx, dy = b[0] - a[0], b[1] - a[1]
    return np.abs(dx * (y - a[1]) - dy * (x - a[0])) / math.hypot(dx, dy)


def polyline_distance(x: np.ndarray, y: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Distance of each point to the polyline ``path`` (segments, ends included).

    >>> polyline_distance(np.array([1.0, 3.0]), np.array([1.0, 0.0]),
    ...                   np.array([[0.0, 0.0], [2.0, 0.0]])).tolist()
    [1.0, 1.0]
    """
    p = np.stack([x, y], axis=1)[:, None, :]
    a, b = path[:-1][None], path[1:][None]
    ab = b - a
    den = np.maximum((ab * ab).sum(-1), 1e-300)
    s = np.clip(((p - a) * ab).sum(-1) / den, 0.0, 1.0)
    q = a + s[..., None] * ab
    return np.sqrt(((p - q) ** 2).sum(-1)).min(axis=1)


def label_distances(log: EpisodeLog) -> tuple[np.ndarray, np.ndarray]:
    """Per tick: the distance the near-miss and collision labels read (``clearance``, or
    the smallest range with no echo at the maximum range) and the path deviation."""
    if "clearance" in log.columns:
        near = log.columns["clearance"]
    else:
        near = clean_ranges(log.readings, log.max_range).min(axis=1)
    dev = np.empty(log.n_ticks)
    x, y = log.columns["x"], log.columns["y"]
    for k, m in enumerate(log.missions):
        rows = log.episode_rows(k)
        dev[rows] = (_line_distance(x[rows], y[rows], m.start, m.goal) if m.path is None
                     else polyline_distance(x[rows], y[rows], m.path))
    return near, dev


def label_log(log: EpisodeLog, th: LabelThresholds) -> np.ndarray:
    """Severity level of every tick under the log's label rule (module docstring)."""
    near, dev = label_distances(log)
    out = labels.severity(near, dev, path_deviation_m=th.path_deviation_m,
                          near_miss_m=th.near_miss_m, collision_m=th.collision_m)
    if "contact" in log.columns:
        out[log.columns["contact"]] = labels.COLLISION
    return out


# ---------------------------------------------------------------------------- frames


def mission_transform(start: tuple, goal: tuple, ref_start: tuple, ref_goal: tuple
                      ) -> tuple[float, float, float, float, float]:
    """The rigid motion that puts mission (start, goal) on the reference mission's line with
    the goals together: ``(cos, sin, angle, tx, ty)`` with ``p' = R p + t``.

    The 21 features read the pose only through the deviation from the start-goal line,
    the distance and bearing to the goal and the progress towards it, all of which this
    motion keeps, so episodes with different missions share one monitor frame.

    >>> c, s, a, tx, ty = mission_transform((0, 0), (1, 0), (0, 0), (0, 2))
    >>> round(a, 6), round(c * 1 - s * 0 + tx, 6), round(s * 1 + c * 0 + ty, 6)
    (1.570796, 0.0, 2.0)
    """
    if (tuple(start), tuple(goal)) == (tuple(ref_start), tuple(ref_goal)):
        return 1.0, 0.0, 0.0, 0.0, 0.0
    a = (math.atan2(ref_goal[1] - ref_start[1], ref_goal[0] - ref_start[0])
         - math.atan2(goal[1] - start[1], goal[0] - start[0]))
    c, s = math.cos(a), math.sin(a)
    tx = ref_goal[0] - (c * goal[0] - s * goal[1])
    ty = ref_goal[1] - (s * goal[0] + c * goal[1])
    return c, s, a, tx, ty


def in_frame(log: EpisodeLog, k: int, ref: Mission) -> dict[str, np.ndarray]:
    """Episode ``k``'s pose columns moved into the frame of mission ``ref``."""
    rows = log.episode_rows(k)
    m = log.missions[k]
    c, s, a, tx, ty = mission_transform(m.start, m.goal, ref.start, ref.goal)
    x, y, th = log.columns["x"][rows], log.columns["y"][rows], log.columns["theta"][rows]
    if a == 0.0 and tx == 0.0 and ty == 0.0:
        return {"x": x, "y": y, "theta": th}
    return {"x": c * x - s * y + tx, "y": s * x + c * y + ty,
            "theta": np.arctan2(np.sin(th + a), np.cos(th + a))}


# ---------------------------------------------------------------------------- tables


def monitor_channels(log: EpisodeLog, clearance_channel: bool | None = None) -> bool:
    """Whether the monitor reads the log's ``clearance_reading`` as its proximity channel
    (``None``: whenever the log has one)."""
    has = "clearance_reading" in log.columns
    if clearance_channel is None:
        return has
    if clearance_channel and not has:
        raise ConfigError("data.clearance_channel: true needs a 'clearance_reading' column, "
                          "which the log does not have")
    return bool(clearance_channel)


def as_episodes(log: EpisodeLog, levels: np.ndarray, clearance_channel: bool):
    """The log as :class:`~navfail.sim.Episodes` (what the window cutter reads), every
    episode moved into the frame of the first episode's mission (:func:`in_frame`)."""
    from navfail.sim.episodes import Episodes

    ref = log.missions[0]
    frames = [in_frame(log, k, ref) for k in range(log.n_episodes)]
    n, T = log.n_episodes, log.n_ticks
    near, dev = label_distances(log)
    f32 = np.float32
    gx, gy = ref.goal
    x = np.concatenate([f["x"] for f in frames]) if n else np.zeros(0)
    y = np.concatenate([f["y"] for f in frames]) if n else np.zeros(0)
    nan = np.full(T, np.nan, dtype=f32)
    return Episodes(
        episode=np.repeat(np.arange(n, dtype=np.int32), log.lengths),
        step=np.concatenate([np.arange(m, dtype=np.int64) for m in log.lengths]),
        x=x.astype(f32), y=y.astype(f32),
        theta=np.concatenate([f["theta"] for f in frames]).astype(f32),
        v=log.columns["v"].astype(f32), omega=log.columns["omega"].astype(f32),
        v_cmd=log.columns.get("v_cmd", nan).astype(f32),
        omega_cmd=log.columns.get("omega_cmd", nan).astype(f32),
        readings=clean_ranges(log.readings, log.max_range).astype(f32),
        min_distance=near.astype(f32), path_deviation=dev.astype(f32),
        distance_to_goal=np.hypot(gx - x, gy - y).astype(f32),
        clearance=(np.minimum(log.columns["clearance_reading"], log.max_range).astype(f32)
                   if clearance_channel else np.zeros(T, dtype=f32)),
        visible_distance=near.astype(f32),
        configuration=np.zeros(T, dtype=np.int8), sigma=np.zeros(T, dtype=f32),
        offsets=log.offsets.astype(np.int64), obstacles=np.zeros((n, 0, 3), dtype=f32),
        n_obstacles=np.zeros(n, dtype=np.int16), layout=np.arange(n, dtype=np.int32),
        configuration_names=("log",))


def extractor_for(log: EpisodeLog, window: int, clearance_channel: bool):
    """The feature extractor for a log: the first episode's mission, the log's tick, beams
    and range."""
    from navfail.features import FeatureExtractor

    m = log.missions[0]
    return FeatureExtractor.for_beams(m.start, m.goal, log.dt, log.max_range,
                                      log.beam_angles_deg, window, clearance_channel)


def build_log_table(log: EpisodeLog, *, window: int = 10, stride: int = 3, horizon: int = 50,
                    n_normal: int | None = 30_000, seed: int = 0,
                    thresholds: LabelThresholds | None = None,
                    clearance_channel: bool | None = None, v_max: float | None = None,
                    protocol: str = "group_kfold"):
    """Labels -> windows -> subsample -> features: the simulator's pipeline on a log.

    ``v_max`` (the speed context's scale) defaults to the log's metadata, else the
    largest speed in the log.
    """
    from navfail.data.table import FeatureTable
    from navfail.features import extract_features
    from navfail.windows import (
        channel_names,
        channel_units,
        make_windows,
        subsample_normals,
        window_counts,
    )

    th = thresholds or LabelThresholds()
    short = np.flatnonzero(log.lengths < window + horizon)
    if len(short):
        k = int(short[0])
        raise LogError(f"{log.files[k] if log.files else 'log'}: episode {log.ids[k]!r} has "
                       f"{int(log.lengths[k])} ticks, fewer than one window and its horizon "
                       f"(data.windows.window + horizon = {window} + {horizon}); drop the "
                       f"episode or lower the window ({len(short)} episode(s) that short)")
    use_reading = monitor_channels(log, clearance_channel)
    levels = label_log(log, th)
    ep = as_episodes(log, levels, use_reading)
    vm = v_max or log.v_max or float(np.abs(log.columns["v"]).max()) or 1.0
    ws = make_windows(ep, levels, window=window, stride=stride, horizon=horizon,
                      cost_ratio=th.cost_ratio, v_max=vm, max_range=log.max_range,
                      clearance=use_reading)
    counts_all = window_counts(ws)
    ws = ws.subset(subsample_normals(ws, n_normal, seed))
    fx = extractor_for(log, window, use_reading)
    return FeatureTable(
        features=extract_features(ws.raw, fx), raw=ws.raw, target=ws.target, cost=ws.cost,
        severity=ws.severity, V=ws.V, U_raw=ws.U_raw, P=ws.P, group=ws.episode,
        order=ws.end_row, layout=None,
        info={"protocol": protocol, "sensing": "paper" if use_reading else "sensed",
              "source": log.source, "files": sorted(set(log.files)),
              "episodes": log.n_episodes, "ticks": log.n_ticks,
              "candidate_windows": counts_all, "windows": window_counts(ws),
              "window": window, "stride": stride, "horizon": horizon, "n_normal": n_normal,
              "feature_config": fx.config(), "beam_angles_deg": list(log.beam_angles_deg),
              "channels": list(channel_names(fx.n_sensors, fx.clearance)),
              "channel_units": list(channel_units(fx.n_sensors, fx.clearance))})
