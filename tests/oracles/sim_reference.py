"""Plain NumPy simulator: the test oracle for the compiled kernels.

Written independently of :mod:`navfail.sim.kernels` (vectorised over sensors and
obstacles instead of scalar loops, its own random-number code) so that agreement
between the two is evidence, not tautology. Slow: one Python iteration a step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from navfail.sim.rng import (
    STREAM_CLEARANCE,
    STREAM_DRIFT,
    STREAM_DROPOUT,
    STREAM_EPISODE,
    STREAM_OBSTACLES,
    STREAM_SENSOR_NOISE,
    episode_keys,
    layout_keys,
    normal_np,
    uniform_np,
)
from navfail.sim.scenarios import Scenario, SimConfig


def wrap(a: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def ray_distances(p: np.ndarray, dirs: np.ndarray, obstacles: np.ndarray, size: float,
                  max_range: float, walls_on: bool = True) -> np.ndarray:
    """Range along each unit direction ``dirs[i]`` from ``p`` to circles (and walls)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        tw = np.where(dirs > 0, (size - p) / dirs, np.where(dirs < 0, -p / dirs, np.inf))
    walls = np.maximum(tw.min(axis=1), 0.0) if walls_on else np.full(len(dirs), np.inf)
    if len(obstacles):
        f = p[None, :] - obstacles[:, :2]  # (m, 2)
        c = (f**2).sum(1) - obstacles[:, 2] ** 2  # (m,)
        b = dirs @ f.T  # (n, m)
        disc = b**2 - c[None, :]
        with np.errstate(invalid="ignore"):
            t = -b - np.sqrt(disc)
        hit = np.where((disc >= 0) & (t >= 0), t, np.inf)
        hit = np.where(c[None, :] <= 0, 0.0, hit)
        walls = np.minimum(walls, hit.min(axis=1))
    return np.minimum(walls, max_range)


@dataclass
class ReferenceEpisode:
    """What the oracle records for one episode (float64)."""

    records: dict[str, np.ndarray]
    readings: np.ndarray
    obstacles: np.ndarray


def place_obstacles(key: np.uint64, cfg: SimConfig, n: int) -> np.ndarray:
    w = cfg.world
    out = []
    c = 0
    while len(out) < n and c < 10_000:
        u = uniform_np(key, STREAM_OBSTACLES, np.arange(3 * c, 3 * c + 3))
        cx, cy = u[0] * w.arena_size, u[1] * w.arena_size
        r = w.radius_min + u[2] * (w.radius_max - w.radius_min)
        ok = (np.hypot(cx - w.start[0], cy - w.start[1]) - r > w.keepout
              and np.hypot(cx - w.goal[0], cy - w.goal[1]) - r > w.keepout)
        if ok:
            out.append((cx, cy, r))
        c += 1
    return np.array(out, dtype=np.float64).reshape(-1, 3)


def run_episode(cfg: SimConfig, seed: int, episode: int) -> ReferenceEpisode:
    """Simulate episode ``episode`` of dataset (cfg, seed) step by step in NumPy."""
    key = episode_keys(seed, np.array([episode]))[0]
    name = cfg.configuration_names[cfg.assign_configurations(seed)[episode]]
    scen: Scenario = cfg.scenarios[name]
    w, rb, sn, ct = cfg.world, cfg.robot, cfg.sensors, cfg.controller
    lkey = key if cfg.layouts == "per_episode" else layout_keys(
        cfg.layout_seed, cfg.assign_layouts(seed)[[episode]])[0]
    obstacles = place_obstacles(lkey, cfg, w.n_obstacles + scen.extra_obstacles)
    angles = np.deg2rad(np.asarray(sn.angles_deg, dtype=np.float64))
    ns = len(angles)
    start, goal = np.array(w.start), np.array(w.goal)
    line = (goal - start) / np.linalg.norm(goal - start)
    pos = start.copy()
    theta = float(np.arctan2(*(goal - start)[::-1]))
    v = omega = bias = 0.0
    u_ep = uniform_np(key, STREAM_EPISODE, np.arange(2))
    rate = scen.drift_rate * (0.5 + u_ep[0]) * (-1.0 if u_ep[1] < 0.5 else 1.0)
    front_half = np.deg2rad(ct.front_half_angle_deg)
    rec: dict[str, list[float]] = {k: [] for k in (
        "x", "y", "theta", "v", "omega", "v_cmd", "omega_cmd",
        "min_distance", "path_deviation", "distance_to_goal", "clearance",
        "visible_distance")}
    readings = []
    for t in range(w.max_steps):
        bearings = theta + angles
        dirs = np.stack([np.cos(bearings), np.sin(bearings)], axis=1)
        r = ray_distances(pos, dirs, obstacles, w.arena_size, sn.max_range, w.walls)
        visible = float(r.min()) if len(r) else sn.max_range
        idx = np.arange(t * ns, (t + 1) * ns)
        r = np.clip(r + scen.sigma * normal_np(key, STREAM_SENSOR_NOISE, idx), 0.0, sn.max_range)
        if scen.dropout > 0:
            r = np.where(uniform_np(key, STREAM_DROPOUT, idx) < scen.dropout, sn.max_range, r)
        readings.append(r)
        d_obs = (np.min(np.hypot(*(pos[None, :] - obstacles[:, :2]).T) - obstacles[:, 2])
                 if len(obstacles) else np.inf)
        if w.walls:
            d_obs = min(d_obs, float(np.min(np.minimum(pos, w.arena_size - pos))))
        c_sigma = max(sn.clearance_sigma, scen.sigma)
        clearance = float(np.clip(d_obs + c_sigma * normal_np(key, STREAM_CLEARANCE,
                                                              np.array([t]))[0],
                                  0.0, sn.max_range))
        to_goal = goal - pos
        d_goal = float(np.hypot(*to_goal))
        # potential field on the sensed ranges
        force = ct.k_att * to_goal / max(d_goal, 1e-9)
        rr = np.maximum(r, 0.05)
        near = rr < ct.influence
        mag = ct.k_rep * scen.repulsion_scale * (1 / rr - 1 / ct.influence) / rr**2
        if ct.bounded:
            mag = np.minimum(mag, ct.repulsion_cap)
        free_left, free_right = r[angles > 0].sum(), r[angles < 0].sum()
        side = np.where((angles < 0) | ((angles == 0) & (free_left >= free_right)), 1.0, -1.0)
        tangent = side[:, None] * np.stack([-dirs[:, 1], dirs[:, 0]], axis=1)
        force = force - ((mag * near)[:, None] * (dirs - ct.k_tangential * tangent)).sum(0)
        err = wrap(np.arctan2(force[1], force[0]) - theta)
        w_cmd = float(np.clip(ct.k_heading * err, -rb.omega_max, rb.omega_max))
        fr = r[np.abs(angles) <= front_half]
        front = min(sn.max_range, fr.min()) if fr.size else sn.max_range
        slow = np.clip((front - ct.stop_dist) / (ct.slow_dist - ct.stop_dist), 0.0, 1.0)
        v_cmd = min(rb.v_max * ct.cruise * scen.speed_scale * max(np.cos(err), 0.0) * slow,
                    rb.v_max)
        dev = abs(line[0] * (pos[1] - start[1]) - line[1] * (pos[0] - start[0]))
        for k, val in (("x", pos[0]), ("y", pos[1]), ("theta", theta), ("v", v),
                       ("omega", omega), ("v_cmd", v_cmd), ("omega_cmd", w_cmd),
                       ("min_distance", d_obs), ("path_deviation", dev),
                       ("distance_to_goal", d_goal), ("clearance", clearance),
                       ("visible_distance", visible)):
            rec[k].append(float(val))
        if d_goal < w.goal_tolerance or (cfg.terminate_on_contact
                                         and d_obs < cfg.labels.collision_m):
            break
        if rate != 0.0:
            bias += rate * w.dt + ct.drift_noise * np.sqrt(w.dt) * normal_np(
                key, STREAM_DRIFT, np.array([t]))[0]
        v_t = np.clip(v_cmd, 0.0, rb.v_max)
        w_t = np.clip(w_cmd + bias, -rb.omega_max, rb.omega_max)
        v += np.clip(v_t - v, -rb.a_max * w.dt, rb.a_max * w.dt)
        omega += np.clip(w_t - omega, -rb.alpha_max * w.dt, rb.alpha_max * w.dt)
        pos = np.clip(pos + v * w.dt * np.array([np.cos(theta), np.sin(theta)]),
                      0.0, w.arena_size)
        theta = wrap(theta + omega * w.dt)
    return ReferenceEpisode({k: np.array(v) for k, v in rec.items()}, np.array(readings),
                            obstacles)
