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
    STREAM_CROSSERS,
    STREAM_DRIFT,
    STREAM_DROPOUT,
    STREAM_DYNAMICS,
    STREAM_EPISODE,
    STREAM_GLASS,
    STREAM_OBSTACLES,
    STREAM_ODOMETRY,
    STREAM_SENSOR_NOISE,
    STREAM_TRAPS,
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
                  max_range: float, walls_on: bool = True, glass: np.ndarray | None = None,
                  glass_cos: float = 1.0) -> np.ndarray:
    """Range along each unit direction ``dirs[i]`` from ``p`` to circles (and walls);
    a ``glass`` circle returns only where the ray meets its surface within the angle of
    ``glass_cos`` from the normal."""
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
        if glass is not None and glass.any():
            with np.errstate(invalid="ignore"):
                # cosine of incidence: the normal at p + t u is (f + t u) / r
                cos_in = -((f[None, :, :] + hit[:, :, None] * dirs[:, None, :])
                           * dirs[:, None, :]).sum(2) / obstacles[None, :, 2]
            hit = np.where(glass[None, :] & np.isfinite(hit) & (cos_in < glass_cos),
                           np.inf, hit)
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


def trap_circles(lkey: np.uint64, cfg: SimConfig) -> np.ndarray:
    """Hazard F4: two templates on the start-goal line, each a gap pair or a U pocket."""
    start, goal = np.array(cfg.world.start), np.array(cfg.world.goal)
    along = goal - start
    d = along / np.linalg.norm(along)
    n = np.array([-d[1], d[0]])
    out = []
    for m in range(cfg.hazards.traps):
        u = uniform_np(lkey, STREAM_TRAPS, 8 * m + np.arange(4))
        c = start + (0.3 + 0.3 * m + 0.15 * u[0]) * along
        if u[1] < 0.5 or not cfg.hazards.trap_pockets:
            r = 0.6 + 0.4 * u[2]
            lo, hi = cfg.hazards.trap_gap
            half = r + 0.5 * (lo + u[3] * (hi - lo))
            out += [(*(c - n * half), r), (*(c + n * half), r)]
        else:
            arms = [c + s * 1.2 * n + 0.5 * a * d for a in range(4) for s in (-1, 1)]
            bottom = [c + 1.5 * d + w * n for w in (-0.6, 0.0, 0.6)]
            out += [(*q, 0.3) for q in arms + bottom]
    return np.array(out).reshape(-1, 3)


def crosser_positions(key: np.uint64, cfg: SimConfig, k: int, t: int) -> np.ndarray:
    """Hazard F1: the ``k`` moving discs at tick ``t``, ``(k, 3)``: each on a straight
    line across the start-goal line, reflected at the arena's edges."""
    h, w = cfg.hazards, cfg.world
    start, goal = np.array(w.start), np.array(w.goal)
    along = goal - start
    out = np.zeros((k, 3))
    for i in range(k):
        u = uniform_np(key, STREAM_CROSSERS, 1 + 8 * i + np.arange(6))
        side = 1.0 if u[1] < 0.5 else -1.0
        ang = np.arctan2(along[1], along[0]) + side * np.pi / 2 + (u[2] - 0.5) * np.pi / 3
        speed = h.crosser_speed[0] + u[3] * (h.crosser_speed[1] - h.crosser_speed[0])
        r = h.crosser_radius[0] + u[4] * (h.crosser_radius[1] - h.crosser_radius[0])
        cruise = cfg.robot.v_max * cfg.controller.cruise
        tc = (0.25 + 0.5 * u[0]) * np.linalg.norm(along) / cruise * (0.6 + 0.8 * u[5])
        p = start + (0.25 + 0.5 * u[0]) * along + speed * (t * w.dt - tc) * np.array(
            [np.cos(ang), np.sin(ang)])
        span = w.arena_size - 2 * r
        q = np.mod(p - r, 2 * span)
        out[i] = (*(r + np.where(q > span, 2 * span - q, q)), r)
    return out


def run_episode(cfg: SimConfig, seed: int, episode: int) -> ReferenceEpisode:
    """Simulate episode ``episode`` of dataset (cfg, seed) step by step in NumPy."""
    key = episode_keys(seed, np.array([episode]))[0]
    name = cfg.configuration_names[cfg.assign_configurations(seed)[episode]]
    scen: Scenario = cfg.scenarios[name]
    w, rb, sn, ct = cfg.world, cfg.robot, cfg.sensors, cfg.controller
    lkey = key if cfg.layouts == "per_episode" else layout_keys(
        cfg.layout_seed, cfg.assign_layouts(seed)[[episode]])[0]
    obstacles = place_obstacles(lkey, cfg, w.n_obstacles + scen.extra_obstacles)
    hz = cfg.hazards
    glass = uniform_np(lkey, STREAM_GLASS, np.arange(len(obstacles))) < hz.glass_share
    if hz.traps:
        obstacles = np.concatenate([obstacles, trap_circles(lkey, cfg)])
    lo, hi = hz.crossers
    n_cross = min(lo + int(uniform_np(key, STREAM_CROSSERS, np.array([0]))[0] * (hi - lo + 1)),
                  hi) if hi > 0 else 0
    glass = np.concatenate([glass, np.zeros(len(obstacles) - len(glass) + n_cross, bool)])
    fixed = obstacles
    glass_cos = np.cos(np.deg2rad(hz.glass_max_incidence_deg))
    scan = 2 * np.pi * np.arange(hz.clearance_rays) / hz.clearance_rays
    scan_dirs = np.stack([np.cos(scan), np.sin(scan)], axis=1)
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
    # hazard F3: a FIFO of commands between the controller and the wheels, and traction
    u_dyn = uniform_np(key, STREAM_DYNAMICS, np.arange(2))
    d_lo, d_hi = (round(s / w.dt) for s in hz.latency_s)
    delay = min(d_lo + int(u_dyn[0] * (d_hi - d_lo + 1)), d_hi) if d_hi > d_lo else d_lo
    t_lo, t_hi = hz.traction
    traction = t_lo + u_dyn[1] * (t_hi - t_lo) if t_hi > t_lo else t_lo
    in_flight: list[tuple[float, float]] = [(0.0, 0.0)] * delay
    # control C2: the pose channels are dead reckoning with its own errors
    odometry = hz.odometry_heading_noise > 0 or hz.odometry_scale > 0
    scale = hz.odometry_scale * (1.0 if uniform_np(key, STREAM_ODOMETRY, np.array([0]))[0]
                                 < 0.5 else -1.0)
    odo, heading_error = pos.copy(), 0.0
    rec: dict[str, list[float]] = {k: [] for k in (
        "x", "y", "theta", "v", "omega", "v_cmd", "omega_cmd",
        "min_distance", "path_deviation", "distance_to_goal", "clearance",
        "visible_distance")}
    readings = []
    for t in range(w.max_steps):
        obstacles = np.concatenate([fixed, crosser_positions(key, cfg, n_cross, t)])
        bearings = theta + angles
        dirs = np.stack([np.cos(bearings), np.sin(bearings)], axis=1)
        r = ray_distances(pos, dirs, obstacles, w.arena_size, sn.max_range, w.walls, glass,
                          glass_cos)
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
        if hz.glass_share > 0:  # the clearance of a virtual scan under the glass rule
            sensed = float(ray_distances(pos, scan_dirs, obstacles, w.arena_size, np.inf,
                                         w.walls, glass, glass_cos).min())
        else:
            sensed = d_obs
        clearance = float(np.clip(sensed + c_sigma * normal_np(key, STREAM_CLEARANCE,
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
        shown = (odo[0], odo[1], wrap(theta + heading_error)) if odometry else (
            pos[0], pos[1], theta)
        for k, val in (("x", shown[0]), ("y", shown[1]), ("theta", shown[2]), ("v", v),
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
        in_flight.append((v_cmd, w_cmd))
        v_a, w_a = in_flight.pop(0)
        v_t = np.clip(v_a, 0.0, rb.v_max)
        w_t = np.clip(w_a + bias, -rb.omega_max, rb.omega_max)
        dv, dw = rb.a_max * traction * w.dt, rb.alpha_max * traction * w.dt
        v += np.clip(v_t - v, -dv, dv)
        omega += np.clip(w_t - omega, -dw, dw)
        before = pos
        pos = np.clip(pos + v * w.dt * np.array([np.cos(theta), np.sin(theta)]),
                      0.0, w.arena_size)
        theta = wrap(theta + omega * w.dt)
        if odometry:
            heading_error += hz.odometry_heading_noise * np.sqrt(w.dt) * normal_np(
                key, STREAM_ODOMETRY, np.array([1 + t]))[0]
            c, s = np.cos(heading_error), np.sin(heading_error)
            step = pos - before
            odo = odo + (1 + scale) * np.array([c * step[0] - s * step[1],
                                                s * step[0] + c * step[1]])
    return ReferenceEpisode({k: np.array(v) for k, v in rec.items()}, np.array(readings),
                            obstacles)
