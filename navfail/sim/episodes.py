"""Simulate many episodes into one struct-of-arrays record (:class:`Episodes`)."""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass

import numpy as np

from navfail.checks import ConfigError, check_int
from navfail.sim import kernels, slots
from navfail.sim.rng import episode_keys, layout_keys
from navfail.sim.scenarios import SimConfig


@dataclass
class Episodes:
    """Per-timestep arrays over all episodes, concatenated in episode order.

    Row ``i`` is one timestep; ``offsets[k]:offsets[k+1]`` are episode ``k``'s rows.
    """

    episode: np.ndarray  # int32 (T,)
    step: np.ndarray  # int16 (T,)
    x: np.ndarray  # float32 (T,) pose, metres
    y: np.ndarray
    theta: np.ndarray  # rad
    v: np.ndarray  # linear velocity, m/s
    omega: np.ndarray  # angular velocity, rad/s
    v_cmd: np.ndarray  # commanded linear velocity
    omega_cmd: np.ndarray  # commanded angular velocity (before drift)
    readings: np.ndarray  # float32 (T, n_sensors) noisy ranges, metres
    min_distance: np.ndarray  # true distance to the nearest obstacle surface
    path_deviation: np.ndarray  # perpendicular distance to the start-goal line
    distance_to_goal: np.ndarray
    clearance: np.ndarray  # noisy clearance channel (true clearance + noise, clipped)
    visible_distance: np.ndarray  # noise-free smallest beam range (what the rays can see)
    configuration: np.ndarray  # int8 (T,) index into configuration_names
    sigma: np.ndarray  # float32 (T,) the configuration's sensor-noise sigma
    offsets: np.ndarray  # int64 (n_episodes + 1,)
    obstacles: np.ndarray  # float32 (n_episodes, max_obstacles, 3): cx, cy, r (moving
    # discs where they were at the episode's last tick)
    n_obstacles: np.ndarray  # int16 (n_episodes,)
    layout: np.ndarray  # int32 (n_episodes,) obstacle-map id of each episode
    configuration_names: tuple[str, ...] = ()

    @property
    def n_episodes(self) -> int:
        return len(self.offsets) - 1

    @property
    def n_steps(self) -> int:
        return len(self.episode)

    @property
    def lengths(self) -> np.ndarray:
        return np.diff(self.offsets)

    def arrays(self) -> dict[str, np.ndarray]:
        """All array fields by name (for caching)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                if f.name != "configuration_names"}

    def episode_slice(self, k: int) -> slice:
        return slice(int(self.offsets[k]), int(self.offsets[k + 1]))


def simulate(cfg: SimConfig, seed: int, episode_ids: np.ndarray | None = None,
             dtype: type = np.float32) -> Episodes:
    """Simulate the episodes ``episode_ids`` (default: all) of dataset (cfg, seed).

    Episode ``k`` depends only on (cfg, seed, k): simulating ids in chunks and
    concatenating gives the same bytes as one call. Records are stored as
    ``dtype`` (float32 by default; the kernel computes in float64).

    >>> cfg = SimConfig.from_dict({"n_episodes": 3})
    >>> ep = simulate(cfg, seed=0)
    >>> ep.n_episodes, ep.readings.shape[1]
    (3, 5)
    """
    check_int("seed", seed, low=0)
    ids = np.arange(cfg.n_episodes) if episode_ids is None else np.asarray(episode_ids)
    if ids.size and not np.issubdtype(ids.dtype, np.integer):
        raise ConfigError(f"episode_ids: must be integers, got dtype {ids.dtype}")
    if ids.size and (ids.min() < 0 or ids.max() >= cfg.n_episodes):
        raise ConfigError(f"episode_ids: must lie in [0, {cfg.n_episodes}), "
                         f"got {ids.min()}..{ids.max()}")
    names = cfg.configuration_names
    conf = cfg.assign_configurations(seed)[ids]
    scen = np.stack([cfg.scenario_vector(n) for n in names])
    params = np.ascontiguousarray(scen[conf]) if len(ids) else np.zeros((0, slots.P_SIZE))
    g = cfg.global_vector()
    angles = cfg.sensor_angles()
    n = len(ids)
    t_max = cfg.world.max_steps
    _check_memory(n, t_max, slots.R_SIZE + len(angles))
    max_obs = cfg.obstacle_rows(int(params[:, slots.P_N_OBSTACLES].max()) if n else 0)
    keys = episode_keys(seed, ids)
    layout = cfg.assign_layouts(seed)[ids]
    lkeys = keys if cfg.layouts == "per_episode" else layout_keys(cfg.layout_seed, layout)
    # every row an episode runs is written by the kernel and only those are kept
    # (_compact), so the buffers need no zeroing
    rec = np.empty((n, t_max, slots.R_SIZE))
    readings = np.empty((n, t_max, len(angles)))
    obstacles = np.zeros((n, max_obs, slots.O_SIZE))
    lengths = np.zeros(n, dtype=np.int64)
    placed = np.zeros(n, dtype=np.int64)
    n_obs = np.zeros(n, dtype=np.int64)
    with kernels.torch_threads_kept():
        kernels.run_batch(keys, lkeys, g, angles, params, obstacles, rec, readings, lengths,
                          placed, n_obs)
    short = np.nonzero(placed < params[:, slots.P_N_OBSTACLES].astype(np.int64))[0]
    if len(short):
        e = int(short[0])
        raise ConfigError(f"data.world.n_obstacles: only {int(placed[e])} of "
                         f"{int(params[e, slots.P_N_OBSTACLES])} obstacles fit clear of start "
                         "and goal "
                         f"(episode {int(ids[e])}); lower n_obstacles, keepout or radius_max")
    return _compact(rec, readings, lengths, n_obs, obstacles, conf, params, names, dtype,
                    layout)


def machine_memory_bytes() -> int | None:
    """Physical memory of this machine, or None where the OS does not say."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):
        return None


def _check_memory(n: int, t_max: int, columns: int) -> None:
    """Refuse a simulation whose buffers (float64, every step of every episode) would not
    fit in this machine's memory, before allocating them."""
    need, have = 8 * n * t_max * columns, machine_memory_bytes()
    if have is not None and need > have:
        raise ConfigError(
            f"data.world.max_steps: {n:,} episodes x {t_max:,} steps need about "
            f"{need / 2 ** 30:,.1f} GiB of simulation buffers, more than this machine's "
            f"{have / 2 ** 30:,.1f} GiB of memory; lower data.world.max_steps or "
            "data.n_episodes")


def _compact(rec: np.ndarray, readings: np.ndarray, lengths: np.ndarray, n_obs: np.ndarray,
             obstacles: np.ndarray, conf: np.ndarray, params: np.ndarray,
             names: tuple[str, ...], dtype: type, layout: np.ndarray) -> Episodes:
    n, t_max = rec.shape[:2]
    mask = np.arange(t_max)[None, :] < lengths[:, None]
    flat = rec[mask].astype(dtype)
    ep = np.repeat(np.arange(n, dtype=np.int32), lengths)
    offsets = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
    step = (np.arange(len(ep)) - offsets[ep]).astype(np.int16)
    cols = {name: np.ascontiguousarray(flat[:, i]) for i, name in enumerate(slots.RECORD_NAMES)}
    return Episodes(
        episode=ep,
        step=step,
        readings=readings[mask].astype(dtype),
        configuration=conf.astype(np.int8)[ep],
        sigma=params[:, slots.P_SIGMA].astype(np.float32)[ep],
        offsets=offsets,
        obstacles=np.ascontiguousarray(obstacles[:, :, :3]).astype(np.float32),
        n_obstacles=n_obs.astype(np.int16),
        layout=np.asarray(layout, dtype=np.int32),
        configuration_names=tuple(names),
        **cols,
    )


def concatenate(parts: list[Episodes]) -> Episodes:
    """Join episode chunks (in order) into one record, renumbering episodes."""
    if not parts:
        raise ConfigError("parts: need at least one Episodes chunk")
    names = parts[0].configuration_names
    max_obs = max(p.obstacles.shape[1] for p in parts)
    base = np.cumsum([0] + [p.n_episodes for p in parts])
    steps = np.cumsum([0] + [p.n_steps for p in parts])
    out: dict[str, np.ndarray] = {}
    for f in dataclasses.fields(Episodes):
        k = f.name
        if k == "configuration_names":
            continue
        if k == "episode":
            chunks = [p.episode + np.int32(b) for p, b in zip(parts, base, strict=False)]
        elif k == "offsets":
            chunks = [[0]] + [p.offsets[1:] + s for p, s in zip(parts, steps, strict=False)]
        elif k == "obstacles":
            chunks = [np.pad(p.obstacles, ((0, 0), (0, max_obs - p.obstacles.shape[1]), (0, 0)))
                      for p in parts]
        else:
            chunks = [getattr(p, k) for p in parts]
        out[k] = np.concatenate(chunks)
    out["offsets"] = out["offsets"].astype(np.int64)
    return Episodes(configuration_names=names, **out)
