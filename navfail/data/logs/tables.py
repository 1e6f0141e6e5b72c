"""A log as the training table: labels, windows, subsampling and features."""

from __future__ import annotations

import numpy as np

from navfail.channels import clean_ranges
from navfail.checks import ConfigError
from navfail.data.logs.frames import in_frame
from navfail.data.logs.labelling import label_distances, label_log
from navfail.data.logs.schema import EpisodeLog, Labels, LogError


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


def extractor_for(log: EpisodeLog, window: int, clearance_channel: bool,
                  command: bool = False, history: int = 0):
    """The feature extractor for a log: the first episode's mission, the log's tick, beams
    and range."""
    from navfail.features import FeatureExtractor

    m = log.missions[0]
    return FeatureExtractor.for_beams(m.start, m.goal, log.dt, log.max_range,
                                      log.beam_angles_deg, window, clearance_channel,
                                      command, history)


def log_commands(log: EpisodeLog, ep) -> np.ndarray:
    """The command channels of a log ``(T, 2)``: at each tick the command logged at the
    tick before (0 at an episode's first), as the simulator's
    (:func:`navfail.windows.sent_commands`). A log without its ``v_cmd`` and
    ``omega_cmd`` columns (a bag's ``bag.topics.cmd``), or with a value that is not a
    finite number, is refused."""
    from navfail.windows import sent_commands

    missing = [c for c in ("v_cmd", "omega_cmd") if c not in log.columns]
    if missing:
        raise ConfigError(f"data.windows.command: true needs the log's 'v_cmd' and "
                          f"'omega_cmd' columns (from a bag: its bag.topics.cmd topic); "
                          f"missing {missing}")
    for c in ("v_cmd", "omega_cmd"):
        bad = ~np.isfinite(np.asarray(log.columns[c], dtype=np.float64))
        if bad.any():
            k = int(np.searchsorted(log.offsets, int(bad.argmax()), side="right") - 1)
            raise ConfigError(f"{log.files[k] if log.files else 'log'}: column {c!r} of "
                              f"episode {log.ids[k]!r} has {int(bad.sum())} value(s) that "
                              "are not finite numbers; data.windows.command needs every "
                              "command")
    return sent_commands(ep)


def build_log_table(log: EpisodeLog, *, window: int = 10, stride: int = 3, horizon: int = 50,
                    n_normal: int | None = 30_000, seed: int = 0,
                    thresholds: Labels | None = None,
                    clearance_channel: bool | None = None, v_max: float | None = None,
                    protocol: str = "group_kfold", command: bool = False, history: int = 0):
    """Labels -> windows -> subsample -> features: the simulator's pipeline on a log.

    ``v_max`` (the speed context's scale) defaults to the log's metadata, else the
    largest speed in the log.
    """
    from navfail.data.table import table_from_windows
    from navfail.windows import make_windows

    th = thresholds or Labels()
    short = np.flatnonzero(log.lengths < window + horizon)
    if len(short):
        k = int(short[0])
        raise LogError(f"{log.files[k] if log.files else 'log'}: episode {log.ids[k]!r} has "
                       f"{int(log.lengths[k])} ticks, fewer than one window and its horizon "
                       f"(data.windows.window + horizon = {window} + {horizon}); drop the "
                       f"episode or lower the window ({len(short)} episode(s) that short)")
    if history > int(log.lengths.max()):
        raise ConfigError(f"data.windows.history: {history} steps exceeds the longest "
                          f"episode of the log ({int(log.lengths.max())} ticks)")
    use_reading = monitor_channels(log, clearance_channel)
    levels = label_log(log, th)
    ep = as_episodes(log, levels, use_reading)
    vm = v_max or log.v_max or float(np.abs(log.columns["v"]).max()) or 1.0
    ws = make_windows(ep, levels, window=window, stride=stride, horizon=horizon,
                      cost_ratio=th.cost_ratio, v_max=vm, max_range=log.max_range,
                      clearance=use_reading,
                      commands=log_commands(log, ep) if command else None, history=history)
    return table_from_windows(
        ws, extractor_for(log, window, use_reading, command, history), n_normal=n_normal,
        seed=seed,
        levels=th.levels,
        info={"protocol": protocol, "sensing": "paper" if use_reading else "sensed",
              "source": log.source, "files": sorted(set(log.files)),
              "bag_import": log.bag_import,
              "episodes": log.n_episodes, "ticks": log.n_ticks,
              "window": window, "stride": stride, "horizon": horizon,
              **({"history": history} if history else {}),
              "beam_angles_deg": list(log.beam_angles_deg)})
