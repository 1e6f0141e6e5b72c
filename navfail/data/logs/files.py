"""Writing and reading episode-log files (Parquet, one row per control tick)."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from navfail.channels import MOTION_LIMIT
from navfail.checks import ConfigError, brief, check_number, check_output_path, check_path
from navfail.data.logs.schema import (
    FORMAT,
    META_KEY,
    OPTIONAL_FLOAT,
    POSE,
    REQUIRED,
    SCHEMA_VERSION,
    EpisodeLog,
    LogError,
    Mission,
    validate,
)
from navfail.files import atomic_write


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
                   v_max=first.v_max, source=", ".join(sorted({lg.source for lg in logs})),
                   # one import's settings for all, or none: files imported differently
                   bag_import=first.bag_import
                   if all(lg.bag_import == first.bag_import for lg in logs) else None)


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
                     source=str(meta.get("source", "")), files=[name] * len(ids),
                     bag_import=_bag_import(meta, name))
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


def _bag_import(meta: dict, name: str) -> dict | None:
    """The metadata's record of the bag import a log came from (optional), or None."""
    got = meta.get("bag_import")
    if got is not None and not isinstance(got, dict):
        raise LogError(f"{name}: metadata bag_import must be a mapping of the import's "
                       f"settings (scripts/import_bag.py writes it), got {type(got).__name__}")
    return got
