"""A minimal numba kernel of the simulator's step: the physical speed reference.

The same scenario and the same step as :mod:`navfail.sim.kernels` (the counter-based
random numbers of :mod:`navfail.sim.rng`, so the trajectories agree), written as one
loop with nothing beyond what the dataset needs: per step the pose, speeds, the noisy
readings and clearance, and the two label distances, written straight into
float32 arrays of the steps run (no padded float64 buffer, no compaction). Only the
``sim`` benchmark uses it, as the ceiling the project's kernel is measured against.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from navfail.sim import slots
from navfail.sim.rng import (
    STREAM_CLEARANCE,
    STREAM_DRIFT,
    STREAM_DROPOUT,
    STREAM_EPISODE,
    STREAM_OBSTACLES,
    STREAM_SENSOR_NOISE,
    normal,
    uniform,
)

#: what the dataset reads per step besides the readings
FIELDS = ("x", "y", "theta", "v", "omega", "min_dist", "path_dev", "clearance")


@nb.njit(cache=True)
def _wrap(a: float) -> float:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


@nb.njit(cache=True)
def run(keys: np.ndarray, layout_keys: np.ndarray, g: np.ndarray, angles: np.ndarray,
        params: np.ndarray, out: np.ndarray, readings: np.ndarray,
        lengths: np.ndarray) -> int:
    """Every episode in turn into ``out[s, FIELDS]`` and ``readings[s]`` (rows of the
    steps run, episode after episode); returns the number of steps."""
    n_beams = angles.shape[0]
    obs = np.empty((64, 3))
    ranges = np.empty(n_beams)
    size, rmax = g[slots.G_ARENA], g[slots.G_MAX_RANGE]
    sx, sy, gx0, gy0 = g[slots.G_START_X], g[slots.G_START_Y], g[slots.G_GOAL_X], \
        g[slots.G_GOAL_Y]
    walls = g[slots.G_WALLS] > 0.0
    dt = g[slots.G_DT]
    s = 0
    for e in range(keys.shape[0]):
        key, p = keys[e], params[e]
        # obstacles: rejection sampling clear of start and goal
        want, n_obs, c = int(p[slots.P_N_OBSTACLES]), 0, 0
        while n_obs < want and c < 10_000:
            cx = uniform(layout_keys[e], STREAM_OBSTACLES, 3 * c) * size
            cy = uniform(layout_keys[e], STREAM_OBSTACLES, 3 * c + 1) * size
            r = g[slots.G_RADIUS_MIN] + uniform(layout_keys[e], STREAM_OBSTACLES, 3 * c + 2) * (
                g[slots.G_RADIUS_MAX] - g[slots.G_RADIUS_MIN])
            c += 1
            if (np.hypot(cx - sx, cy - sy) - r > g[slots.G_KEEPOUT]
                    and np.hypot(cx - gx0, cy - gy0) - r > g[slots.G_KEEPOUT]):
                obs[n_obs, 0], obs[n_obs, 1], obs[n_obs, 2] = cx, cy, r
                n_obs += 1
        x, y = sx, sy
        theta = np.arctan2(gy0 - y, gx0 - x)
        v = w = bias = 0.0
        rate = p[slots.P_DRIFT_RATE] * (0.5 + uniform(key, STREAM_EPISODE, 0))
        if uniform(key, STREAM_EPISODE, 1) < 0.5:
            rate = -rate
        sigma, dropout = p[slots.P_SIGMA], p[slots.P_DROPOUT]
        t_max = int(g[slots.G_MAX_STEPS])
        length = t_max
        for t in range(t_max):
            # sensing: rays against the circles (and walls), noise, dropout
            for i in range(n_beams):
                a = theta + angles[i]
                ux, uy = np.cos(a), np.sin(a)
                d = np.inf
                if walls:
                    d = np.inf
                    if ux > 0.0:
                        d = min(d, (size - x) / ux)
                    elif ux < 0.0:
                        d = min(d, -x / ux)
                    if uy > 0.0:
                        d = min(d, (size - y) / uy)
                    elif uy < 0.0:
                        d = min(d, -y / uy)
                    d = max(d, 0.0)
                for j in range(n_obs):
                    fx, fy = x - obs[j, 0], y - obs[j, 1]
                    reach = obs[j, 2] + rmax + 1e-6  # beyond the range: never hit
                    if fx * fx + fy * fy > reach * reach:
                        continue
                    cc = fx * fx + fy * fy - obs[j, 2] * obs[j, 2]
                    if cc <= 0.0:
                        d = 0.0
                        continue
                    b = fx * ux + fy * uy
                    disc = b * b - cc
                    if disc >= 0.0:
                        tt = -b - np.sqrt(disc)
                        if tt >= 0.0:
                            d = min(d, tt)
                ranges[i] = min(d, rmax)
            for i in range(n_beams):
                r = ranges[i] + sigma * normal(key, STREAM_SENSOR_NOISE, t * n_beams + i)
                r = min(max(r, 0.0), rmax)
                if dropout > 0.0 and uniform(key, STREAM_DROPOUT, t * n_beams + i) < dropout:
                    r = rmax
                ranges[i] = r
            d_obs = np.inf
            if walls:
                d_obs = min(min(x, size - x), min(y, size - y))
            for j in range(n_obs):
                d_obs = min(d_obs, np.hypot(x - obs[j, 0], y - obs[j, 1]) - obs[j, 2])
            d_goal = np.hypot(gx0 - x, gy0 - y)
            # the potential-field controller on the noisy readings
            fxa = g[slots.G_K_ATT] * (gx0 - x) / max(d_goal, 1e-9)
            fya = g[slots.G_K_ATT] * (gy0 - y) / max(d_goal, 1e-9)
            d0, k_rep = g[slots.G_INFLUENCE], g[slots.G_K_REP] * p[slots.P_REP_SCALE]
            front, left, right = rmax, 0.0, 0.0
            for i in range(n_beams):
                if angles[i] > 0.0:
                    left += ranges[i]
                elif angles[i] < 0.0:
                    right += ranges[i]
            for i in range(n_beams):
                r = max(ranges[i], 0.05)
                if abs(angles[i]) <= g[slots.G_FRONT_HALF_ANGLE]:
                    front = min(front, ranges[i])
                if r < d0:
                    mag = k_rep * (1.0 / r - 1.0 / d0) / (r * r)
                    if g[slots.G_BOUNDED] > 0.0:
                        mag = min(mag, g[slots.G_REP_CAP])
                    a = theta + angles[i]
                    side = 1.0 if angles[i] < 0.0 or (angles[i] == 0.0 and left >= right) \
                        else -1.0
                    fxa -= mag * (np.cos(a) + side * g[slots.G_K_TAN] * np.sin(a))
                    fya -= mag * (np.sin(a) - side * g[slots.G_K_TAN] * np.cos(a))
            err = _wrap(np.arctan2(fya, fxa) - theta)
            w_max = g[slots.G_OMEGA_MAX]
            w_cmd = min(max(g[slots.G_K_HEADING] * err, -w_max), w_max)
            span = max(g[slots.G_SLOW_DIST] - g[slots.G_STOP_DIST], 1e-9)
            slow = min(max((front - g[slots.G_STOP_DIST]) / span, 0.0), 1.0)
            v_cmd = min(g[slots.G_V_MAX] * g[slots.G_CRUISE] * p[slots.P_SPEED_SCALE]
                        * max(np.cos(err), 0.0) * slow, g[slots.G_V_MAX])
            # what the dataset keeps
            row = out[s]
            row[0], row[1], row[2], row[3], row[4] = x, y, theta, v, w
            row[5] = d_obs
            dx, dy = gx0 - sx, gy0 - sy
            row[6] = abs(dx * (y - sy) - dy * (x - sx)) / np.hypot(dx, dy)
            cs = max(g[slots.G_CLEARANCE_SIGMA], sigma)
            row[7] = min(max(d_obs + cs * normal(key, STREAM_CLEARANCE, t), 0.0), rmax)
            for i in range(n_beams):
                readings[s, i] = ranges[i]
            s += 1
            if d_goal < g[slots.G_GOAL_TOL] or (
                    g[slots.G_TERMINATE_ON_CONTACT] > 0.0 and d_obs < g[slots.G_CONTACT_DIST]):
                length = t + 1
                break
            # drift, then the acceleration-limited unicycle step
            if rate != 0.0:
                bias = bias + rate * dt + g[slots.G_DRIFT_NOISE] * np.sqrt(dt) * normal(
                    key, STREAM_DRIFT, t)
            dv, dw = g[slots.G_A_MAX] * dt, g[slots.G_ALPHA_MAX] * dt
            vt = min(max(v_cmd, 0.0), g[slots.G_V_MAX])
            wt = min(max(w_cmd + bias, -w_max), w_max)
            v += min(max(vt - v, -dv), dv)
            w += min(max(wt - w, -dw), dw)
            x = min(max(x + v * np.cos(theta) * dt, 0.0), size)
            y = min(max(y + v * np.sin(theta) * dt, 0.0), size)
            theta = _wrap(theta + w * dt)
        lengths[e] = length
    return s
