"""Episode logs in Parquet: the format any producer writes and navfail trains on.

The simulator (``scripts/simulate.py export=...``,
:mod:`navfail.data.sim_recordings`), the ROS bag importer (``scripts/import_bag.py``)
and a user's own code are producers; training, the Python API and replay read it.
Schema version 1 (``docs/logs.md`` has the full description, units and frames):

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

>>> from navfail.data.sim_recordings import log_from_episodes
>>> from navfail.sim import SimConfig, simulate
>>> cfg = SimConfig.from_dict({"n_episodes": 2})
>>> log = log_from_episodes(simulate(cfg, 0), cfg)
>>> log.n_episodes, log.beam_angles_deg
(2, (-90.0, -45.0, 0.0, 45.0, 90.0))
>>> bool((label_log(log, Labels()) == log.columns["severity"]).all())
True

The package's modules: :mod:`~navfail.data.logs.schema` (the format and its checks),
:mod:`~navfail.data.logs.files` (writing and reading), :mod:`~navfail.data.logs.labelling`
(the label rule), :mod:`~navfail.data.logs.frames` (one mission frame) and
:mod:`~navfail.data.logs.tables` (a log as the training table).
"""

from navfail.data.logs.files import (
    check_log_target,
    check_same_layout,
    log_files,
    read_log,
    write_log,
)
from navfail.data.logs.frames import in_frame, mission_transform
from navfail.data.logs.labelling import label_distances, label_log, polyline_distance
from navfail.data.logs.schema import (
    FORMAT,
    META_KEY,
    OPTIONAL_FLOAT,
    POSE,
    REQUIRED,
    SCHEMA_VERSION,
    TICK_TOLERANCE,
    EpisodeLog,
    Labels,
    LogError,
    Mission,
    validate,
)
from navfail.data.logs.tables import as_episodes, build_log_table, extractor_for, monitor_channels

__all__ = ["FORMAT", "META_KEY", "OPTIONAL_FLOAT", "POSE", "REQUIRED", "SCHEMA_VERSION",
           "TICK_TOLERANCE", "EpisodeLog", "Labels", "LogError", "Mission",
           "as_episodes", "build_log_table", "check_log_target", "check_same_layout",
           "extractor_for", "in_frame", "label_distances", "label_log", "log_files",
           "mission_transform", "monitor_channels", "polyline_distance", "read_log",
           "validate", "write_log"]
