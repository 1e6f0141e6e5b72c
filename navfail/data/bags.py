"""ROS bags (ROS 2 sqlite3 / MCAP, ROS 1) into episode logs, with no ROS installation.

Reading is the ``rosbags`` library's (pure Python). :func:`import_bags` aligns the
configured topics to the control tick and returns an
:class:`~navfail.data.logs.EpisodeLog` (``docs/logs.md``, "ROS bags", is the full
rule set):

- time is each message's header stamp (the bag's receive time where a message has
  no header or a zero stamp);
- ticks run every ``dt`` from the first moment both odometry and a scan exist to
  the last (the last tick may lie up to ``dt / 2`` past the last message of either,
  its values held); an odometry or scan gap longer than ``split_gap_s``, or a new value on
  the optional episode topic, ends the episode (each bag is at least one episode);
- ``nav_msgs/msg/Odometry``: pose x, y, yaw and twist v (linear x), omega
  (angular z), linearly interpolated at the tick (yaw unwrapped first);
- ``sensor_msgs/msg/LaserScan``: the scan nearest in time; each configured beam
  angle reads the minimum over its sector ``angle +- beam_half_width_deg`` of the
  valid returns (finite, within ``[range_min, range_max]``); a sector without a
  valid return is no echo (+inf, read as the maximum range);
- optional ``geometry_msgs/msg/Twist`` commands (held from the latest message, 0
  before the first), ``std_msgs/msg/Bool`` contact (held, false before the first),
  a clearance topic (``std_msgs/msg/Float32`` / ``Float64`` or
  ``sensor_msgs/msg/Range``, the nearest in time), ``nav_msgs/msg/Path`` as the
  reference path and ``geometry_msgs/msg/PoseStamped`` as the goal (the latest one
  at the episode's start, else the first during it);
- poses are taken in the odometry frame as they come (no TF lookup); the path and
  goal must be in that frame.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from navfail import labels
from navfail.channels import BEAM_ANGLES_DEG, MAX_RANGE
from navfail.checks import (
    ConfigError,
    bounds,
    brief,
    check_path,
    from_mapping,
    reject_unknown,
)
from navfail.data.logs import EpisodeLog, Labels, LogError, Mission, label_log, validate

TOPICS = ("odom", "scan", "cmd", "path", "goal", "contact", "clearance", "episode")
REQUIRED_TOPICS = ("odom", "scan")
CLEARANCE_TYPES = ("std_msgs/msg/Float32", "std_msgs/msg/Float64", "sensor_msgs/msg/Range")
EXPECTED = {"odom": ("nav_msgs/msg/Odometry",), "scan": ("sensor_msgs/msg/LaserScan",),
            "cmd": ("geometry_msgs/msg/Twist", "geometry_msgs/msg/TwistStamped"),
            "path": ("nav_msgs/msg/Path",), "goal": ("geometry_msgs/msg/PoseStamped",),
            "contact": ("std_msgs/msg/Bool",), "clearance": CLEARANCE_TYPES,
            "episode": None}  # any message with a `data` field


@dataclass(frozen=True)
class BagImport:
    """How topics become ticks (``configs/import_bag.yaml`` documents each field)."""

    topics: dict[str, str | None] = field(default_factory=lambda: {
        "odom": "/odom", "scan": "/scan"})
    #: 1 ms at least: a tick rate of 1 kHz, ten times any navigation stack's
    dt: float = field(default=0.1, metadata=bounds(1e-3))
    max_range: float = field(default=MAX_RANGE, metadata=bounds(0.0, open_low=True))
    beam_angles_deg: tuple[float, ...] = field(default=BEAM_ANGLES_DEG,
                                               metadata=bounds(-360.0, 360.0, min_len=1))
    beam_half_width_deg: float = field(default=22.5,
                                       metadata=bounds(0.0, 180.0, open_low=True))
    split_gap_s: float = field(default=1.0, metadata=bounds(0.0, open_low=True))
    min_ticks: int = field(default=2, metadata=bounds(2))
    max_stamp_backstep_s: float = field(default=0.1, metadata=bounds(0.0))

    @classmethod
    def from_dict(cls, d: dict[str, Any], prefix: str = "bag") -> BagImport:
        """The settings of a ``bag`` config block; errors name ``<prefix>.<field>``."""
        at = f"{prefix}." if prefix else ""
        out = from_mapping(cls, d, prefix, extra=("topics",))
        topics = dict(d.get("topics") or {})
        reject_unknown(f"{at}topics", topics, TOPICS)
        for t in REQUIRED_TOPICS:
            if not topics.get(t):
                raise ConfigError(f"{at}topics.{t}: required (the {EXPECTED[t][0]} topic)")
        directions = [round(a % 360.0, 9) for a in out.beam_angles_deg]  # -180 and 180: one
        if len(set(directions)) != len(directions):
            raise ConfigError(f"{at}beam_angles_deg: each beam direction once (angles modulo "
                              f"360), got {list(out.beam_angles_deg)}")
        out = dataclasses.replace(out, topics={k: v for k, v in topics.items() if v})
        if out.split_gap_s <= out.dt:
            raise ConfigError(f"{at}split_gap_s: must exceed dt ({out.dt}), got "
                              f"{out.split_gap_s}")
        return out

    def to_record(self) -> dict[str, Any]:
        """Plain types, as an imported log's metadata records the import (``bag_import``)."""
        d = dataclasses.asdict(self)
        return d | {"beam_angles_deg": list(self.beam_angles_deg)}


def import_differences(settings: BagImport, recorded: dict[str, Any] | None) -> str | None:
    """One line naming each bag setting where ``settings`` differ from those the training
    log was imported with (``recorded``: a monitor's ``bag_import``); None where they
    agree or nothing was recorded. A replay with other topics labels by other sources.

    >>> print(import_differences(BagImport(), BagImport(topics={"odom": "/odom",
    ...       "scan": "/scan", "clearance": "/clearance"}).to_record()))
    bag.topics.clearance: none here, '/clearance' at the training log's import
    """
    if not recorded:
        return None
    now = settings.to_record()
    diffs = []
    topics = sorted(set(now["topics"]) | set(recorded.get("topics") or {}))
    for t in topics:
        a, b = now["topics"].get(t), (recorded.get("topics") or {}).get(t)
        if a != b:
            diffs.append(f"bag.topics.{t}: {repr(a) if a else 'none'} here, "
                         f"{repr(b) if b else 'none'} at the training log's import")
    for k, v in now.items():
        if k != "topics" and k in recorded and recorded[k] != v:
            diffs.append(f"bag.{k}: {v!r} here, {recorded[k]!r} at the training log's import")
    return "; ".join(diffs) or None


def bag_paths(path: str | Path, field: str = "bags") -> list[Path]:
    """The bags under ``path``: itself if it is a bag (a rosbag2 folder with
    ``metadata.yaml``, a ``.db3`` / ``.mcap`` file or a ROS 1 ``.bag``), else every bag
    directly inside it, sorted by name."""
    p = check_path(field, path)
    if _is_bag(p):
        return [p]
    if p.is_dir():
        found = sorted(c for c in p.iterdir() if _is_bag(c))
        if found:
            return found
        raise ConfigError(f"{field}: {p} is neither a bag nor a folder of bags (a rosbag2 "
                          "folder with metadata.yaml, a .db3 / .mcap file or a ROS 1 .bag)")
    if p.exists():
        raise ConfigError(f"{field}: {p} is not a bag (a rosbag2 folder with metadata.yaml, a "
                          ".db3 / .mcap file or a ROS 1 .bag)")
    raise ConfigError(f"{field}: no such file or folder {p}")


def _is_bag(p: Path) -> bool:
    if p.is_dir():
        return (p / "metadata.yaml").is_file()
    return p.is_file() and p.suffix in (".bag", ".db3", ".mcap")


def label_source(settings: BagImport) -> str:
    """One line saying what the labels of a bag import read, from its topic settings: a
    topic left out changes the labels without an error (the ranges stand in for the
    clearance, the start-goal line for the planned path, the last pose for the goal).

    >>> print(label_source(BagImport()).replace("; ", ";\\n"))
    labels: near-miss and collision from the ranges (no clearance topic), no contact topic;
    path deviation from the start-goal line (no path topic);
    goal from the last pose (no goal or path topic)
    """
    t = {k: v for k, v in settings.topics.items() if v}
    near = (f"the clearance topic {t['clearance']}" if "clearance" in t
            else "the ranges (no clearance topic)")
    contact = (f"contact from {t['contact']}" if "contact" in t else "no contact topic")
    path = (f"the planned path {t['path']}" if "path" in t
            else "the start-goal line (no path topic)")
    goal = (f"the goal topic {t['goal']}" if "goal" in t else
            f"the path's end ({t['path']})" if "path" in t else
            "the last pose (no goal or path topic)")
    return (f"labels: near-miss and collision from {near}, {contact}; path deviation from "
            f"{path}; goal from {goal}")


def import_bags(path: str | Path, settings: BagImport,
                thresholds: Labels | None = None, workers: int = 1) -> EpisodeLog:
    """Every bag under ``path`` as one episode log; episode ids are ``<bag name>`` or
    ``<bag name>/<k>`` where a bag splits into several. The per-tick ``severity``
    column is the project's label of each tick (:func:`navfail.data.logs.label_log`).
    ``workers > 1`` reads that many bags at a time, one per worker process; the log is
    the same bytes (the bags are joined in the same order)."""
    bags = bag_paths(path)
    parts = []
    if workers > 1 and len(bags) > 1:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(min(workers, len(bags)),
                                 mp_context=multiprocessing.get_context("spawn")) as pool:
            for bag_parts in pool.map(_import_one, bags, [settings] * len(bags)):
                parts.extend(bag_parts)
    else:
        for bag in bags:
            parts.extend(_import_one(bag, settings))
    log = _log_of(parts, settings, thresholds)
    if log is None:
        raise ConfigError(f"bags: no episode of at least {settings.min_ticks} ticks with "
                          f"both {settings.topics['odom']} and {settings.topics['scan']} in "
                          f"{path}")
    return log


def import_bag_log(bag: Path, settings: BagImport,
                   thresholds: Labels | None = None) -> EpisodeLog | None:
    """One bag as an episode log, or None if it holds no episode (one bag at a time: a
    fleet's folder replays in the memory of one bag)."""
    return _log_of(_import_one(bag, settings), settings, thresholds)


def _log_of(parts: list[dict[str, Any]], settings: BagImport,
            thresholds: Labels | None) -> EpisodeLog | None:
    if not parts:
        return None
    keys = [set(p) for p in parts]
    for p, k in zip(parts, keys, strict=True):
        if k != keys[0]:
            other = parts[keys.index(keys[0])]["file"]
            raise LogError(f"{p['file']}: carries {sorted(k - keys[0]) or 'no'} extra and lacks "
                           f"{sorted(keys[0] - k) or 'no'} columns compared with {other} "
                           "(an optional topic in some bags only); import them separately "
                           "or leave the topic out")
    ids = [p["id"] for p in parts]
    lengths = np.array([len(p["t"]) for p in parts])
    names = [c for c in parts[0] if c not in ("id", "readings", "mission", "file")]
    log = EpisodeLog(
        ids=ids, offsets=np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64),
        columns={c: np.concatenate([p[c] for p in parts]) for c in names},
        readings=np.concatenate([p["readings"] for p in parts]), dt=settings.dt,
        beam_angles_deg=settings.beam_angles_deg, max_range=settings.max_range,
        missions=[p["mission"] for p in parts], source="rosbag import",
        files=[p["file"] for p in parts], bag_import=settings.to_record())
    validate(log)
    log.columns["severity"] = label_log(log, thresholds or Labels()).astype(np.int8)
    return log


def _import_one(bag: Path, s: BagImport) -> list[dict[str, Any]]:
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.typesys import Stores, get_typestore

    streams: dict[str, list] = {k: [] for k in s.topics}
    try:
        with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as r:
            by_topic = {c.topic: c for c in r.connections}
            for key in REQUIRED_TOPICS:
                if s.topics[key] not in by_topic:
                    raise LogError(f"{bag}: no topic {s.topics[key]!r} (topics.{key}); the "
                                   f"bag has {brief(sorted(by_topic))}")
            conns = []
            for key, topic in s.topics.items():
                c = by_topic.get(topic)
                if c is None:  # a topic named in the settings is one the user expects
                    raise LogError(f"{bag}: no topic {topic!r} (topics.{key}); the bag has "
                                   f"{brief(sorted(by_topic))}. Leave topics.{key} null for "
                                   "bags without it")
                allowed = EXPECTED[key]
                if allowed is not None and c.msgtype not in allowed:
                    raise LogError(f"{bag}: topic {topic!r} (topics.{key}) is {c.msgtype}; "
                                   f"expected {' or '.join(allowed)}")
                conns.append(c)
            key_of = {v: k for k, v in s.topics.items()}
            for conn, t_bag, raw in r.messages(connections=conns):
                msg = r.deserialize(raw, conn.msgtype)
                streams[key_of[conn.topic]].append((_stamp(msg, t_bag), msg))
    except (AnyReaderError, FileNotFoundError) as e:
        raise LogError(f"{bag}: cannot read the bag ({str(e).splitlines()[0][:160]})") from None
    for key in streams:
        _check_time_order(bag, key, s.topics[key], streams[key], s.max_stamp_backstep_s)
        streams[key].sort(key=lambda m: m[0])
    return _episodes(bag, streams, s)


def _check_time_order(bag: Path, key: str, topic: str, msgs: list, tolerance: float) -> None:
    """Refuse a topic whose header stamps, in recording order, fall behind the latest
    stamp before them by more than ``tolerance``: a clock jump or a replayed stretch,
    which sorting by stamp would weave into the earlier data (small falls are publishers'
    reordering, sorted). The whole stream is judged, not each step: a long run of small
    backward steps adds up."""
    if len(msgs) < 2:
        return
    t = np.array([m[0] for m in msgs])
    latest = np.maximum.accumulate(t)
    behind = latest - t
    i = int(np.argmax(behind))
    if behind[i] > tolerance:
        j = int(np.argmax(t[:i] >= latest[i]))  # the message it falls behind
        raise LogError(f"{bag}: topic {topic!r} (topics.{key}): header stamps run backwards "
                       f"by {behind[i]:.3f} s at message {i + 1} of {len(t)} (stamp "
                       f"{t[i]:.3f} s, after {latest[i]:.3f} s at message {j + 1}); a clock "
                       "jump or a replayed stretch, which sorting by time would weave into "
                       "the earlier data. Fix the stamps or split the bag there; "
                       f"max_stamp_backstep_s (now {tolerance:g} s) is the reordering "
                       "accepted")


def _stamp(msg: Any, t_bag: int) -> float:
    h = getattr(msg, "header", None)
    if h is not None and (h.stamp.sec or h.stamp.nanosec):
        return h.stamp.sec + h.stamp.nanosec * 1e-9
    return t_bag * 1e-9


def _yaw(q: Any) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def _dedup(t: np.ndarray) -> np.ndarray:
    """Indices keeping the first message of each distinct stamp (time order)."""
    return np.flatnonzero(np.concatenate([[True], np.diff(t) > 0])) if len(t) else \
        np.zeros(0, dtype=np.int64)


class _Sectors:
    """Per scan geometry, which rays feed each configured beam."""

    def __init__(self, s: BagImport) -> None:
        self.s = s
        self.cache: dict[tuple, np.ndarray] = {}

    def reduce(self, scan: Any) -> np.ndarray:
        r = np.asarray(scan.ranges, dtype=np.float64)
        key = (len(r), float(scan.angle_min), float(scan.angle_increment))
        mask = self.cache.get(key)
        if mask is None:
            ang = scan.angle_min + scan.angle_increment * np.arange(len(r))
            half = math.radians(self.s.beam_half_width_deg)
            d = [np.abs(np.angle(np.exp(1j * (ang - math.radians(a)))))
                 for a in self.s.beam_angles_deg]
            mask = np.stack([x <= half + 1e-9 for x in d])  # (beams, rays)
            self.cache[key] = mask
        with np.errstate(invalid="ignore"):
            ok = np.isfinite(r) & (r >= scan.range_min) & (r <= scan.range_max)
        vals = np.where(mask & ok[None], r[None], np.inf)
        return vals.min(axis=1) if vals.shape[1] else np.full(len(mask), np.inf)


def _episodes(bag: Path, st: dict[str, list], s: BagImport) -> list[dict[str, Any]]:
    odom, scans = st["odom"], st["scan"]
    if not odom or not scans:
        return []
    to = np.array([m[0] for m in odom])
    keep = _dedup(to)
    to = to[keep]
    om = [odom[i][1] for i in keep]
    ox = np.array([m.pose.pose.position.x for m in om])
    oy = np.array([m.pose.pose.position.y for m in om])
    oyaw = np.unwrap(np.array([_yaw(m.pose.pose.orientation) for m in om]))
    ov = np.array([m.twist.twist.linear.x for m in om])
    ow = np.array([m.twist.twist.angular.z for m in om])
    ts = np.array([m[0] for m in scans])
    keep = _dedup(ts)
    ts = ts[keep]
    sectors = _Sectors(s)
    sr = np.stack([sectors.reduce(scans[i][1]) for i in keep])
    # episode boundaries: gaps in either stream, or a new value on the episode topic
    held = _optional_streams(st)
    cuts = [(a[i] + a[i + 1]) / 2 for a in (to, ts)  # the middle of each long gap
            for i in np.flatnonzero(np.diff(a) > s.split_gap_s)]
    ep_msgs = st.get("episode", [])
    last = None
    for t, m in ep_msgs:
        v = getattr(m, "data", None)
        if last is not None and v != last:
            cuts.append(t)
        last = v
    cuts = sorted(cuts)
    bounds = [-math.inf, *cuts, math.inf]
    out = []
    for a, b in itertools.pairwise(bounds):
        io = (to >= a) & (to < b)
        is_ = (ts >= a) & (ts < b)
        if io.sum() < 2 or not is_.any():
            continue
        # from the first moment both streams exist; the last tick may lie up to dt / 2
        # past the last message of either (its values held)
        t0 = max(to[io][0], ts[is_][0])
        t1 = min(to[io][-1], ts[is_][-1]) + s.dt / 2
        n = math.floor((t1 - t0) / s.dt + 1e-9) + 1
        if n < s.min_ticks:
            continue
        tick = t0 + s.dt * np.arange(n)
        # scans: the nearest in time within this episode
        sti = np.flatnonzero(is_)
        pos = _nearest(ts[sti], tick)
        rec: dict[str, Any] = {"t": tick, "file": str(bag)}
        oi = np.flatnonzero(io)
        for name, arr in (("x", ox), ("y", oy), ("v", ov), ("omega", ow)):
            rec[name] = np.interp(tick, to[oi], arr[oi])
        yaw = np.interp(tick, to[oi], oyaw[oi])
        rec["theta"] = np.arctan2(np.sin(yaw), np.cos(yaw))
        rec["readings"] = sr[sti][pos]
        if held is not None:
            tc, vc = held["clearance"]
            if len(tc):
                rec["clearance"] = vc[_nearest(tc, tick)]
            for name, (tt, vals, before) in held["latest"].items():
                if len(tt):
                    j = np.searchsorted(tt, tick, side="right") - 1
                    rec[name] = np.where(j >= 0, vals[np.maximum(j, 0)], before)
        path = _at_start(st.get("path", []), tick[0], tick[-1])
        goal = _at_start(st.get("goal", []), tick[0], tick[-1])
        poly = None
        if path is not None and len(path.poses) >= 2:
            poly = np.array([[p.pose.position.x, p.pose.position.y] for p in path.poses])
        if goal is not None:
            g = (float(goal.pose.position.x), float(goal.pose.position.y))
        elif poly is not None:
            g = (float(poly[-1, 0]), float(poly[-1, 1]))
        else:
            g = (float(rec["x"][-1]), float(rec["y"][-1]))
        start = (float(poly[0, 0]), float(poly[0, 1])) if poly is not None else \
            (float(rec["x"][0]), float(rec["y"][0]))
        if start == g:
            continue  # a robot that never moved and has no goal: nothing to learn
        rec["mission"] = Mission(start, g, poly)
        out.append(rec)
    for k, rec in enumerate(out):
        rec["id"] = bag.stem if len(out) == 1 else f"{bag.stem}/{k}"
    return out


def _optional_streams(st: dict[str, list]) -> dict[str, Any]:
    """The optional topics as arrays, once per bag: clearance (nearest in time), and the
    held ones (latest at or before the tick; the value before the first message)."""
    def arr(key: str, fn) -> tuple[np.ndarray, np.ndarray]:
        msgs = st.get(key, [])
        return (np.array([m[0] for m in msgs]), np.array([fn(m[1]) for m in msgs]))

    tw = [(t, getattr(m, "twist", m)) for t, m in st.get("cmd", [])]
    t_cmd = np.array([t for t, _ in tw])
    latest = {"v_cmd": (t_cmd, np.array([w.linear.x for _, w in tw]), 0.0),
              "omega_cmd": (t_cmd, np.array([w.angular.z for _, w in tw]), 0.0),
              "contact": (*arr("contact", lambda m: bool(m.data)), False)}
    return {"clearance": arr("clearance", lambda m: float(getattr(m, "range", getattr(
        m, "data", np.nan)))), "latest": latest}


def _nearest(t: np.ndarray, tick: np.ndarray) -> np.ndarray:
    if len(t) == 1:
        return np.zeros(len(tick), dtype=np.int64)
    pos = np.clip(np.searchsorted(t, tick), 1, len(t) - 1)
    return np.where(np.abs(tick - t[pos - 1]) <= np.abs(t[pos] - tick), pos - 1, pos)


def _at_start(msgs: list, t0: float, t1: float) -> Any:
    """The latest message at or before ``t0``, else the first before ``t1``."""
    before = [m for t, m in msgs if t <= t0]
    if before:
        return before[-1]
    during = [m for t, m in msgs if t <= t1]
    return during[0] if during else None


def severity_counts(log: EpisodeLog) -> dict[str, int]:
    """Ticks per severity level of an imported log."""
    levels = log.columns["severity"]
    return {name: int((levels == k).sum()) for k, name in enumerate(labels.SEVERITY_NAMES)}
