"""Compiled (numba) simulator: geometry, sensing, potential-field control, episodes.

One episode is :func:`run_episode`; :func:`run_batch` runs many in parallel
(``prange`` over episodes). All randomness comes from :mod:`navfail.sim.rng`
keyed by the episode, so results do not depend on the thread count.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator

import numba as nb
import numpy as np

from navfail.sim import slots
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
    normal,
    uniform,
)

_MAX_CANDIDATES = 10_000


_torch_threads_kept = False


@contextlib.contextmanager
def torch_threads_kept() -> Iterator[None]:
    """Wrap the parallel kernels' calls: torch's thread count is the same afterwards.

    numba's OpenMP threading layer sets OpenMP's thread count to ``NUMBA_NUM_THREADS`` when
    its threads start (at a process's first parallel kernel), and torch follows OpenMP's
    count unless it has been told one. A process that simulated its data would then train
    on numba's thread count and one that read the same data from the cache on torch's own,
    with different results whenever the two differ (e.g. under ``NUMBA_NUM_THREADS=1``).
    Once torch's count has been put back, later calls do nothing. A process that imports
    torch only after simulating still gets numba's count.
    """
    global _torch_threads_kept
    torch = sys.modules.get("torch")
    if _torch_threads_kept or torch is None:
        yield
        return
    n = torch.get_num_threads()
    try:
        yield
    finally:
        torch.set_num_threads(n)
        _torch_threads_kept = True


@nb.njit(cache=True)
def wrap_angle(a: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (a + np.pi) % (2.0 * np.pi) - np.pi


@nb.njit(cache=True)
def ray_circle(px: float, py: float, ux: float, uy: float,
               cx: float, cy: float, r: float) -> float:
    """Distance along the unit ray (p, u) to circle (c, r); inf if missed, 0 if inside."""
    fx = px - cx
    fy = py - cy
    c = fx * fx + fy * fy - r * r
    if c <= 0.0:
        return 0.0
    b = fx * ux + fy * uy
    disc = b * b - c
    if disc < 0.0:
        return np.inf
    t = -b - np.sqrt(disc)
    if t < 0.0:
        return np.inf
    return t


@nb.njit(cache=True)
def ray_walls(px: float, py: float, ux: float, uy: float, size: float) -> float:
    """Distance along the unit ray (p, u) to the walls of the square [0, size]^2."""
    t = np.inf
    if ux > 0.0:
        t = min(t, (size - px) / ux)
    elif ux < 0.0:
        t = min(t, -px / ux)
    if uy > 0.0:
        t = min(t, (size - py) / uy)
    elif uy < 0.0:
        t = min(t, -py / uy)
    return max(t, 0.0)


@nb.njit(cache=True)
def cast(x: float, y: float, ux: float, uy: float, obstacles: np.ndarray, n_obs: int,
         g: np.ndarray, reach_max: float) -> float:
    """Noise-free range along the unit ray (x, y, u), exact up to ``reach_max`` (a ray is
    not cast at an obstacle whose surface lies further: beyond the sensor's maximum range
    it cannot shorten a capped reading; ``inf``: every obstacle).

    Walls stop a ray only when the world has walls (``G_WALLS``); otherwise the
    arena's edge bounds the pose but is not an obstacle, for rays and labels alike.
    A glass obstacle (hazard F2) returns only near normal incidence (the angle between
    the ray and the surface normal within ``G_GLASS_COS``); otherwise the ray passes.
    """
    d = ray_walls(x, y, ux, uy, g[slots.G_ARENA]) if g[slots.G_WALLS] > 0.0 else np.inf
    for j in range(n_obs):
        fx, fy = x - obstacles[j, 0], y - obstacles[j, 1]
        reach = obstacles[j, 2] + reach_max + 1e-6  # a margin far above rounding
        if fx * fx + fy * fy <= reach * reach:
            hit = ray_circle(x, y, ux, uy, obstacles[j, 0], obstacles[j, 1], obstacles[j, 2])
            if obstacles[j, slots.O_KIND] == slots.K_GLASS and 0.0 < hit < np.inf:
                nx = (fx + ux * hit) / obstacles[j, 2]  # the surface normal at the hit
                ny = (fy + uy * hit) / obstacles[j, 2]
                if -(nx * ux + ny * uy) < g[slots.G_GLASS_COS]:
                    hit = np.inf
            d = min(d, hit)
    return d


@nb.njit(cache=True)
def true_ranges(x: float, y: float, theta: float, obstacles: np.ndarray, n_obs: int,
                g: np.ndarray, angles: np.ndarray, out: np.ndarray) -> None:
    """Noise-free range of each sensor ray, capped at the maximum range."""
    rmax = g[slots.G_MAX_RANGE]
    for i in range(angles.shape[0]):
        a = theta + angles[i]
        out[i] = min(cast(x, y, np.cos(a), np.sin(a), obstacles, n_obs, g, rmax), rmax)


@nb.njit(cache=True)
def sensed_clearance(x: float, y: float, obstacles: np.ndarray, n_obs: int, g: np.ndarray,
                     d_true: float) -> float:
    """What the clearance channel measures: the true clearance ``d_true``, or, where the
    world has glass (hazard F2), the nearest return of a virtual 360-degree scan of
    ``G_CLEARANCE_RAYS`` rays under the same glass rule as the beams."""
    if g[slots.G_GLASS_SHARE] <= 0.0:
        return d_true
    m = int(g[slots.G_CLEARANCE_RAYS])
    best = np.inf
    for i in range(m):
        a = 2.0 * np.pi * i / m
        best = min(best, cast(x, y, np.cos(a), np.sin(a), obstacles, n_obs, g, np.inf))
    return best


@nb.njit(cache=True)
def reflect(x: float, lo: float, hi: float) -> float:
    """``x`` folded into [lo, hi] by reflection at both ends (a bouncing coordinate)."""
    span = hi - lo
    if span <= 0.0:
        return lo
    y = (x - lo) % (2.0 * span)
    if y > span:
        y = 2.0 * span - y
    return lo + y


@nb.njit(cache=True)
def move_crossers(key: int, t: int, g: np.ndarray, obstacles: np.ndarray, n_obs: int) -> None:
    """Put each moving disc (hazard F1) where it is at tick ``t``: a straight line across
    the start-goal line at constant speed, reflecting at the arena's edges. A pure
    function of (episode key, t) on its own stream, so rollouts from any tick are exact.

    Disc k crosses the start-goal line at a fraction 0.25-0.75 of its length, heading
    within 30 degrees of perpendicular, near the time a cruising robot would get there
    (0.6-1.4 x), with its speed and radius from the configured ranges."""
    if g[slots.G_CROSSERS_MAX] <= 0.0:
        return
    sx, sy = g[slots.G_START_X], g[slots.G_START_Y]
    lx, ly = g[slots.G_GOAL_X] - sx, g[slots.G_GOAL_Y] - sy
    length = np.hypot(lx, ly)
    heading = np.arctan2(ly, lx)
    cruise = max(g[slots.G_V_MAX] * g[slots.G_CRUISE], 1e-9)
    size = g[slots.G_ARENA]
    for j in range(n_obs):
        kind = obstacles[j, slots.O_KIND]
        if kind < slots.K_CROSSER:
            continue
        b = 1 + 8 * int(kind - slots.K_CROSSER)
        f = 0.25 + 0.5 * uniform(key, STREAM_CROSSERS, b)
        side = 1.0 if uniform(key, STREAM_CROSSERS, b + 1) < 0.5 else -1.0
        ang = heading + side * 0.5 * np.pi + (uniform(key, STREAM_CROSSERS, b + 2) - 0.5) \
            * (np.pi / 3.0)
        v = g[slots.G_CROSSER_V_MIN] + uniform(key, STREAM_CROSSERS, b + 3) * (
            g[slots.G_CROSSER_V_MAX] - g[slots.G_CROSSER_V_MIN])
        r = g[slots.G_CROSSER_R_MIN] + uniform(key, STREAM_CROSSERS, b + 4) * (
            g[slots.G_CROSSER_R_MAX] - g[slots.G_CROSSER_R_MIN])
        tc = f * length / cruise * (0.6 + 0.8 * uniform(key, STREAM_CROSSERS, b + 5))
        s = t * g[slots.G_DT] - tc
        obstacles[j, 0] = reflect(sx + f * lx + np.cos(ang) * v * s, r, size - r)
        obstacles[j, 1] = reflect(sy + f * ly + np.sin(ang) * v * s, r, size - r)
        obstacles[j, 2] = r


@nb.njit(cache=True)
def sense(key: int, t: int, x: float, y: float, theta: float, obstacles: np.ndarray,
          n_obs: int, g: np.ndarray, angles: np.ndarray, sigma: float, dropout: float,
          out: np.ndarray) -> float:
    """Noisy readings: true range + N(0, sigma^2), clipped to [0, max]; dropout -> max.

    Returns the smallest noise-free range (what the beams could see at best). Moving
    discs (hazard F1) are first put where they are at tick ``t``.
    """
    move_crossers(key, t, g, obstacles, n_obs)
    true_ranges(x, y, theta, obstacles, n_obs, g, angles, out)
    n = angles.shape[0]
    rmax = g[slots.G_MAX_RANGE]
    visible = rmax
    for i in range(n):
        visible = min(visible, out[i])
        r = out[i] + sigma * normal(key, STREAM_SENSOR_NOISE, t * n + i)
        r = min(max(r, 0.0), rmax)
        if dropout > 0.0 and uniform(key, STREAM_DROPOUT, t * n + i) < dropout:
            r = rmax
        out[i] = r
    return visible


@nb.njit(cache=True)
def min_surface_distance(x: float, y: float, obstacles: np.ndarray, n_obs: int,
                         g: np.ndarray) -> float:
    """True distance from the robot centre to the nearest obstacle surface (or wall,
    when the world has walls)."""
    d = np.inf
    if g[slots.G_WALLS] > 0.0:
        size = g[slots.G_ARENA]
        d = min(min(x, size - x), min(y, size - y))
    for j in range(n_obs):
        d = min(d, np.hypot(x - obstacles[j, 0], y - obstacles[j, 1]) - obstacles[j, 2])
    return d


@nb.njit(cache=True)
def noisy_clearance(key: int, t: int, d: float, g: np.ndarray, sigma: float) -> float:
    """The clearance channel: true clearance + N(0, max(clearance_sigma, sigma)^2),
    clipped to [0, max range] (what a 360-degree scan or a costmap reports)."""
    s = max(g[slots.G_CLEARANCE_SIGMA], sigma)
    c = d + s * normal(key, STREAM_CLEARANCE, t)
    return min(max(c, 0.0), g[slots.G_MAX_RANGE])


@nb.njit(cache=True)
def path_deviation(x: float, y: float, g: np.ndarray) -> float:
    """Perpendicular distance from (x, y) to the start-goal line."""
    sx = g[slots.G_START_X]
    sy = g[slots.G_START_Y]
    dx = g[slots.G_GOAL_X] - sx
    dy = g[slots.G_GOAL_Y] - sy
    return abs(dx * (y - sy) - dy * (x - sx)) / np.hypot(dx, dy)


@nb.njit(cache=True)
def place_obstacles(key: int, g: np.ndarray, n_obs: int, out: np.ndarray) -> int:
    """Rejection-sample ``n_obs`` circles clear of the start and goal regions."""
    size = g[slots.G_ARENA]
    rmin = g[slots.G_RADIUS_MIN]
    rmax = g[slots.G_RADIUS_MAX]
    keep = g[slots.G_KEEPOUT]
    placed = 0
    for c in range(_MAX_CANDIDATES):
        if placed == n_obs:
            break
        cx = uniform(key, STREAM_OBSTACLES, 3 * c) * size
        cy = uniform(key, STREAM_OBSTACLES, 3 * c + 1) * size
        r = rmin + uniform(key, STREAM_OBSTACLES, 3 * c + 2) * (rmax - rmin)
        ds = np.hypot(cx - g[slots.G_START_X], cy - g[slots.G_START_Y])
        dg = np.hypot(cx - g[slots.G_GOAL_X], cy - g[slots.G_GOAL_Y])
        if ds - r > keep and dg - r > keep:
            out[placed, 0] = cx
            out[placed, 1] = cy
            out[placed, 2] = r
            placed += 1
    return placed


@nb.njit(cache=True)
def place_traps(layout_key: int, g: np.ndarray, out: np.ndarray, n: int) -> int:
    """Hazard F4: ``G_TRAPS`` templates (at most ``TRAPS_PER_MAP``) on the start-goal
    line (at 30-45 % and 60-75 % of its length) after row ``n``; returns the rows in
    use. Each is a gap pair
    (two circles of radius 0.6-1.0 m, their surfaces ``G_GAP_MIN``-``G_GAP_MAX`` apart
    across the line) or a U-shaped pocket opening towards the start (11 circles of
    0.3 m: arms 2.4 m apart and 1.5 m deep), where a potential field stalls."""
    sx, sy = g[slots.G_START_X], g[slots.G_START_Y]
    lx, ly = g[slots.G_GOAL_X] - sx, g[slots.G_GOAL_Y] - sy
    length = np.hypot(lx, ly)
    dx, dy = lx / length, ly / length
    nx, ny = -dy, dx
    for m in range(min(int(g[slots.G_TRAPS]), slots.TRAPS_PER_MAP)):
        b = 8 * m
        f = 0.3 + 0.3 * m + 0.15 * uniform(layout_key, STREAM_TRAPS, b)
        cx, cy = sx + f * lx, sy + f * ly
        pair = uniform(layout_key, STREAM_TRAPS, b + 1) < 0.5
        if pair or g[slots.G_TRAP_POCKETS] <= 0.0:  # a gap pair
            r = 0.6 + 0.4 * uniform(layout_key, STREAM_TRAPS, b + 2)
            gap = g[slots.G_GAP_MIN] + uniform(layout_key, STREAM_TRAPS, b + 3) * (
                g[slots.G_GAP_MAX] - g[slots.G_GAP_MIN])
            for s in (-1.0, 1.0):
                out[n, 0] = cx + s * nx * (r + 0.5 * gap)
                out[n, 1] = cy + s * ny * (r + 0.5 * gap)
                out[n, 2] = r
                out[n, slots.O_KIND] = slots.K_SOLID
                n += 1
        else:  # a U pocket: two arms along the line, closed on the goal's side
            for a in range(4):
                for s in (-1.0, 1.0):
                    out[n, 0] = cx + s * nx * 1.2 + dx * 0.5 * a
                    out[n, 1] = cy + s * ny * 1.2 + dy * 0.5 * a
                    out[n, 2] = 0.3
                    out[n, slots.O_KIND] = slots.K_SOLID
                    n += 1
            for w in (-0.6, 0.0, 0.6):
                out[n, 0] = cx + dx * 1.5 + nx * w
                out[n, 1] = cy + dy * 1.5 + ny * w
                out[n, 2] = 0.3
                out[n, slots.O_KIND] = slots.K_SOLID
                n += 1
    return n


@nb.njit(cache=True)
def build_world(key: int, layout_key: int, g: np.ndarray, n_random: int,
                out: np.ndarray) -> tuple[int, int]:
    """The obstacle rows of an episode: ``n_random`` circles of the map
    (:func:`place_obstacles`), the glass among them (F2), the trap templates (F4) and
    the episode's moving discs at tick 0 (F1). Returns (random circles placed, rows)."""
    placed = place_obstacles(layout_key, g, n_random, out)
    for j in range(placed):
        glass = (g[slots.G_GLASS_SHARE] > 0.0
                 and uniform(layout_key, STREAM_GLASS, j) < g[slots.G_GLASS_SHARE])
        out[j, slots.O_KIND] = slots.K_GLASS if glass else slots.K_SOLID
    n = placed
    if g[slots.G_TRAPS] > 0.0:
        n = place_traps(layout_key, g, out, n)
    if g[slots.G_CROSSERS_MAX] > 0.0:
        lo, hi = int(g[slots.G_CROSSERS_MIN]), int(g[slots.G_CROSSERS_MAX])
        k = min(lo + int(uniform(key, STREAM_CROSSERS, 0) * (hi - lo + 1)), hi)
        for i in range(k):
            out[n + i, slots.O_KIND] = slots.K_CROSSER + i
        n += k
        move_crossers(key, 0, g, out, n)
    return placed, n


@nb.njit(cache=True)
def controller(readings: np.ndarray, x: float, y: float, theta: float, g: np.ndarray,
               angles: np.ndarray, rep_scale: float, speed_scale: float) -> tuple:
    """Potential field on the sensed ranges -> commanded (v, omega)."""
    gx = g[slots.G_GOAL_X] - x
    gy = g[slots.G_GOAL_Y] - y
    dg = max(np.hypot(gx, gy), 1e-9)
    fx = g[slots.G_K_ATT] * gx / dg
    fy = g[slots.G_K_ATT] * gy / dg
    d0 = g[slots.G_INFLUENCE]
    k_rep = g[slots.G_K_REP] * rep_scale
    k_tan = g[slots.G_K_TAN]
    front = g[slots.G_MAX_RANGE]
    left = 0.0
    right = 0.0
    for i in range(angles.shape[0]):
        if angles[i] > 0.0:
            left += readings[i]
        elif angles[i] < 0.0:
            right += readings[i]
    for i in range(angles.shape[0]):
        r = max(readings[i], 0.05)
        if abs(angles[i]) <= g[slots.G_FRONT_HALF_ANGLE]:
            front = min(front, readings[i])
        if r < d0:
            mag = k_rep * (1.0 / r - 1.0 / d0) / (r * r)
            if g[slots.G_BOUNDED] > 0.0:
                mag = min(mag, g[slots.G_REP_CAP])
            a = theta + angles[i]
            # Tangential (vortex) part: pass an obstacle on the side it was seen,
            # a head-on one towards the freer side; this escapes local minima.
            side = 1.0 if angles[i] < 0.0 or (angles[i] == 0.0 and left >= right) else -1.0
            fx -= mag * (np.cos(a) + side * k_tan * np.sin(a))
            fy -= mag * (np.sin(a) - side * k_tan * np.cos(a))
    err = wrap_angle(np.arctan2(fy, fx) - theta)
    w_max = g[slots.G_OMEGA_MAX]
    w_cmd = min(max(g[slots.G_K_HEADING] * err, -w_max), w_max)
    span = max(g[slots.G_SLOW_DIST] - g[slots.G_STOP_DIST], 1e-9)
    slow = min(max((front - g[slots.G_STOP_DIST]) / span, 0.0), 1.0)
    v_cmd = g[slots.G_V_MAX] * g[slots.G_CRUISE] * speed_scale * max(np.cos(err), 0.0) * slow
    v_cmd = min(v_cmd, g[slots.G_V_MAX])
    return v_cmd, w_cmd


@nb.njit(cache=True)
def integrate(x: float, y: float, theta: float, v: float, w: float, v_target: float,
              w_target: float, g: np.ndarray, traction: float) -> tuple:
    """Acceleration-limited unicycle step, the limits scaled by ``traction`` (hazard F3;
    1 on a dry floor); returns the new (x, y, theta, v, omega)."""
    dt = g[slots.G_DT]
    dv = g[slots.G_A_MAX] * traction * dt
    dw = g[slots.G_ALPHA_MAX] * traction * dt
    v_target = min(max(v_target, 0.0), g[slots.G_V_MAX])
    w_target = min(max(w_target, -g[slots.G_OMEGA_MAX]), g[slots.G_OMEGA_MAX])
    v = v + min(max(v_target - v, -dv), dv)
    w = w + min(max(w_target - w, -dw), dw)
    size = g[slots.G_ARENA]
    x = min(max(x + v * np.cos(theta) * dt, 0.0), size)
    y = min(max(y + v * np.sin(theta) * dt, 0.0), size)
    theta = wrap_angle(theta + w * dt)
    return x, y, theta, v, w


@nb.njit(cache=True)
def episode_dynamics(key: int, g: np.ndarray) -> tuple[int, float]:
    """Hazard F3: the episode's command delay (ticks, a FIFO between the commands and the
    wheels) and its traction factor; (0, 1.0) when off."""
    lo, hi = int(g[slots.G_DELAY_MIN]), int(g[slots.G_DELAY_MAX])
    d = lo
    if hi > lo:
        d = min(lo + int(uniform(key, STREAM_DYNAMICS, 0) * (hi - lo + 1)), hi)
    t_lo, t_hi = g[slots.G_TRACTION_MIN], g[slots.G_TRACTION_MAX]
    traction = t_lo
    if t_hi > t_lo:
        traction = t_lo + uniform(key, STREAM_DYNAMICS, 1) * (t_hi - t_lo)
    return d, traction


@nb.njit(cache=True)
def delay_command(q: np.ndarray, d: int, v: float, w: float) -> tuple[float, float]:
    """Queue the command (v, w) behind the ``d`` in flight (``q``: pairs, oldest first)
    and return the one that reaches the wheels now; without delay, (v, w) itself."""
    if d == 0:
        return v, w
    va, wa = q[0], q[1]
    for i in range(d - 1):
        q[2 * i] = q[2 * i + 2]
        q[2 * i + 1] = q[2 * i + 3]
    q[2 * d - 2] = v
    q[2 * d - 1] = w
    return va, wa


@nb.njit(cache=True)
def odometry_on(g: np.ndarray) -> bool:
    return g[slots.G_ODO_HEADING] > 0.0 or g[slots.G_ODO_SCALE] > 0.0


@nb.njit(cache=True)
def odometry_scale(key: int, g: np.ndarray) -> float:
    """Control C2: the episode's odometry scale error, of size ``G_ODO_SCALE``, signed."""
    s = g[slots.G_ODO_SCALE]
    return s if uniform(key, STREAM_ODOMETRY, 0) < 0.5 else -s


@nb.njit(cache=True)
def odometry_step(key: int, t: int, odo: np.ndarray, dx: float, dy: float, scale: float,
                  g: np.ndarray) -> None:
    """Control C2: dead reckoning ``odo = (x, y, heading error)`` after a true displacement
    (dx, dy): the heading error takes a random-walk step, and the displacement enters
    rotated by it and scaled by ``1 + scale``. Physics and labels keep the truth."""
    odo[2] += g[slots.G_ODO_HEADING] * np.sqrt(g[slots.G_DT]) * normal(key, STREAM_ODOMETRY,
                                                                       1 + t)
    c, s = np.cos(odo[2]), np.sin(odo[2])
    odo[0] += (1.0 + scale) * (c * dx - s * dy)
    odo[1] += (1.0 + scale) * (s * dx + c * dy)


@nb.njit(cache=True)
def drift_rate(key: int, g: np.ndarray, p: np.ndarray) -> float:
    """Signed per-episode drift rate (rad/s^2): magnitude in [0.5, 1.5] x nominal."""
    rate = p[slots.P_DRIFT_RATE] * (0.5 + uniform(key, STREAM_EPISODE, 0))
    if uniform(key, STREAM_EPISODE, 1) < 0.5:
        rate = -rate
    return rate


@nb.njit(cache=True)
def drift_step(key: int, t: int, bias: float, rate: float, g: np.ndarray) -> float:
    """Gradual command perturbation: a ramp plus a random walk on the omega command."""
    if rate == 0.0:
        return bias
    dt = g[slots.G_DT]
    return bias + rate * dt + g[slots.G_DRIFT_NOISE] * np.sqrt(dt) * normal(key, STREAM_DRIFT, t)


@nb.njit(cache=True)
def run_episode(key: int, layout_key: int, g: np.ndarray, angles: np.ndarray, p: np.ndarray,
                obstacles: np.ndarray, rec: np.ndarray, readings: np.ndarray) -> tuple:
    """Simulate one episode into ``rec[t, :]`` and ``readings[t, :]``; returns (length,
    random circles placed, obstacle rows).

    The map comes from ``layout_key`` (the episode's own key for a new map
    every episode, a shared layout's key otherwise); everything else from ``key``.
    """
    placed, n_obs = build_world(key, layout_key, g, int(p[slots.P_N_OBSTACLES]), obstacles)
    x = g[slots.G_START_X]
    y = g[slots.G_START_Y]
    theta = np.arctan2(g[slots.G_GOAL_Y] - y, g[slots.G_GOAL_X] - x)
    v = 0.0
    w = 0.0
    bias = 0.0
    rate = drift_rate(key, g, p)
    delay, traction = episode_dynamics(key, g)
    queue = np.zeros(2 * slots.MAX_DELAY)
    odo_on = odometry_on(g)
    scale = odometry_scale(key, g)
    odo = np.array([x, y, 0.0])
    max_steps = int(g[slots.G_MAX_STEPS])
    length = max_steps
    for t in range(max_steps):
        visible = sense(key, t, x, y, theta, obstacles, n_obs, g, angles, p[slots.P_SIGMA],
                        p[slots.P_DROPOUT], readings[t])
        d_obs = min_surface_distance(x, y, obstacles, n_obs, g)
        d_goal = np.hypot(g[slots.G_GOAL_X] - x, g[slots.G_GOAL_Y] - y)
        v_cmd, w_cmd = controller(readings[t], x, y, theta, g, angles,
                                  p[slots.P_REP_SCALE], p[slots.P_SPEED_SCALE])
        r = rec[t]
        if odo_on:  # control C2: the pose channels are odometry
            r[slots.R_X] = odo[0]
            r[slots.R_Y] = odo[1]
            r[slots.R_THETA] = wrap_angle(theta + odo[2])
        else:
            r[slots.R_X] = x
            r[slots.R_Y] = y
            r[slots.R_THETA] = theta
        r[slots.R_V] = v
        r[slots.R_OMEGA] = w
        r[slots.R_V_CMD] = v_cmd
        r[slots.R_OMEGA_CMD] = w_cmd
        r[slots.R_MIN_DIST] = d_obs
        r[slots.R_PATH_DEV] = path_deviation(x, y, g)
        r[slots.R_DIST_GOAL] = d_goal
        r[slots.R_CLEARANCE] = noisy_clearance(
            key, t, sensed_clearance(x, y, obstacles, n_obs, g, d_obs), g, p[slots.P_SIGMA])
        r[slots.R_VISIBLE] = visible
        if d_goal < g[slots.G_GOAL_TOL] or (
            g[slots.G_TERMINATE_ON_CONTACT] > 0.0 and d_obs < g[slots.G_CONTACT_DIST]
        ):
            length = t + 1
            break
        bias = drift_step(key, t, bias, rate, g)
        va, wa = delay_command(queue, delay, v_cmd, w_cmd)
        x1, y1, theta, v, w = integrate(x, y, theta, v, w, va, wa + bias, g, traction)
        if odo_on:
            odometry_step(key, t, odo, x1 - x, y1 - y, scale, g)
        x, y = x1, y1
    return length, placed, n_obs


@nb.njit(cache=True, parallel=True)
def run_batch(keys: np.ndarray, layout_keys: np.ndarray, g: np.ndarray, angles: np.ndarray,
              params: np.ndarray, obstacles: np.ndarray, rec: np.ndarray, readings: np.ndarray,
              lengths: np.ndarray, placed: np.ndarray, n_obs: np.ndarray) -> None:
    """Run ``len(keys)`` episodes in parallel into preallocated buffers."""
    for e in nb.prange(keys.shape[0]):
        length, k, n = run_episode(keys[e], layout_keys[e], g, angles, params[e],
                                   obstacles[e], rec[e], readings[e])
        lengths[e] = length
        placed[e] = k
        n_obs[e] = n


@nb.njit(cache=True, parallel=True)
def sense_batch(keys: np.ndarray, t: np.ndarray, state: np.ndarray, obstacles: np.ndarray,
                n_obs: np.ndarray, g: np.ndarray, angles: np.ndarray, params: np.ndarray,
                active: np.ndarray, readings: np.ndarray, visible: np.ndarray,
                d_obs: np.ndarray, clearance: np.ndarray, cmd: np.ndarray) -> None:
    """Sense, measure and command every active episode at its step ``t[e]`` (lockstep).

    The same scalar functions as :func:`run_episode` and the environment, so a batch of
    episodes stepped together follows exactly the trajectories of one-by-one stepping.
    ``state[e]`` is ``(x, y, theta, v, omega)``.
    """
    for e in nb.prange(keys.shape[0]):
        if not active[e]:
            continue
        x, y, th = state[e, 0], state[e, 1], state[e, 2]
        p = params[e]
        visible[e] = sense(keys[e], t[e], x, y, th, obstacles[e], n_obs[e], g, angles,
                           p[slots.P_SIGMA], p[slots.P_DROPOUT], readings[e])
        d_obs[e] = min_surface_distance(x, y, obstacles[e], n_obs[e], g)
        clearance[e] = noisy_clearance(
            keys[e], t[e], sensed_clearance(x, y, obstacles[e], n_obs[e], g, d_obs[e]), g,
            p[slots.P_SIGMA])
        v_cmd, w_cmd = controller(readings[e], x, y, th, g, angles, p[slots.P_REP_SCALE],
                                  p[slots.P_SPEED_SCALE])
        cmd[e, 0] = v_cmd
        cmd[e, 1] = w_cmd


@nb.njit(cache=True, parallel=True)
def command_batch(state: np.ndarray, readings: np.ndarray, g: np.ndarray, angles: np.ndarray,
                  mask: np.ndarray, cmd: np.ndarray) -> None:
    """The potential-field controller of global vector ``g`` (nominal gains) on the
    current readings of every episode in ``mask``: a fallback controller's commands."""
    for e in nb.prange(state.shape[0]):
        if not mask[e]:
            continue
        v_cmd, w_cmd = controller(readings[e], state[e, 0], state[e, 1], state[e, 2], g,
                                  angles, 1.0, 1.0)
        cmd[e, 0] = v_cmd
        cmd[e, 1] = w_cmd


@nb.njit(cache=True, parallel=True)
def advance_batch(keys: np.ndarray, t: np.ndarray, state: np.ndarray, bias: np.ndarray,
                  rate: np.ndarray, g: np.ndarray, v_cmd: np.ndarray, w_cmd: np.ndarray,
                  active: np.ndarray, queue: np.ndarray, delay: np.ndarray,
                  traction: np.ndarray, odo: np.ndarray, scale: np.ndarray) -> None:
    """Drift, delay, integrate and count one step of every active episode (as the
    environment); ``odo`` follows where odometry errs (control C2)."""
    odo_on = odometry_on(g)
    for e in nb.prange(keys.shape[0]):
        if not active[e]:
            continue
        bias[e] = drift_step(keys[e], t[e], bias[e], rate[e], g)
        va, wa = delay_command(queue[e], delay[e], v_cmd[e], w_cmd[e])
        x, y, th, v, w = integrate(state[e, 0], state[e, 1], state[e, 2], state[e, 3],
                                   state[e, 4], va, wa + bias[e], g, traction[e])
        if odo_on:
            odometry_step(keys[e], t[e], odo[e], x - state[e, 0], y - state[e, 1], scale[e],
                          g)
        state[e, 0] = x
        state[e, 1] = y
        state[e, 2] = th
        state[e, 3] = v
        state[e, 4] = w
        t[e] += 1


@nb.njit(cache=True)
def lookahead_step(key: int, tt: int, s: np.ndarray, obstacles: np.ndarray, n_obs: int,
                   g: np.ndarray, angles: np.ndarray, p: np.ndarray, rate: float,
                   delay: int, traction: float, thresholds: np.ndarray, sensed: bool,
                   r: np.ndarray, nxt: np.ndarray) -> tuple[int, bool]:
    """One step of the nominal controller from ``s`` (x, y, theta, v, omega, bias, then
    the commands in flight) at tick ``tt``: its severity level and whether it is at the
    goal; unless it is, the next state goes to ``nxt``. ``thresholds``: path deviation,
    near-miss and collision metres."""
    x, y, th, v, w, b = s[0], s[1], s[2], s[3], s[4], s[5]
    vis = sense(key, tt, x, y, th, obstacles, n_obs, g, angles, p[slots.P_SIGMA],
                p[slots.P_DROPOUT], r)
    d = min_surface_distance(x, y, obstacles, n_obs, g)
    near = vis if sensed else d
    level = 0
    if path_deviation(x, y, g) > thresholds[0]:
        level = 1
    if near < thresholds[1]:
        level = 2
    if d < thresholds[2]:
        level = 3
    if np.hypot(g[slots.G_GOAL_X] - x, g[slots.G_GOAL_Y] - y) < g[slots.G_GOAL_TOL]:
        return level, True
    v_cmd, w_cmd = controller(r, x, y, th, g, angles, p[slots.P_REP_SCALE],
                              p[slots.P_SPEED_SCALE])
    b = drift_step(key, tt, b, rate, g)
    for i in range(6, slots.S_SIZE):
        nxt[i] = s[i]
    va, wa = delay_command(nxt[6:], delay, v_cmd, w_cmd)
    x, y, th, v, w = integrate(x, y, th, v, w, va, wa + b, g, traction)
    nxt[0], nxt[1], nxt[2], nxt[3], nxt[4], nxt[5] = x, y, th, v, w, b
    return level, False


@nb.njit(cache=True, parallel=True)
def lookahead_batch(keys: np.ndarray, t: np.ndarray, state: np.ndarray, bias: np.ndarray,
                    rate: np.ndarray, queue: np.ndarray, delay: np.ndarray,
                    traction: np.ndarray, obstacles: np.ndarray, n_obs: np.ndarray,
                    g: np.ndarray, angles: np.ndarray, params: np.ndarray,
                    active: np.ndarray, horizon: int,
                    thresholds: np.ndarray, sensed: bool, c_t0: np.ndarray, c_n: np.ndarray,
                    c_done: np.ndarray, c_states: np.ndarray, c_levels: np.ndarray,
                    out: np.ndarray) -> None:
    """Worst severity level in the next ``horizon`` steps of each active episode if the
    nominal controller drove from now on (the privileged oracle of the closed loop).

    Uses the episode's own random streams, so it sees the very noise and drift the
    episode will meet. ``thresholds``: path deviation, near-miss and collision metres.

    The rollout is a pure function of the tick and the state, so each episode keeps its
    last one (``c_*``: start tick, steps evaluated, ended, states ``(horizon + 2, 6)``
    and levels, ``(horizon + 2, S_SIZE)``): when the episode now stands bit for bit on a
    state of that rollout, the commands in flight included (it
    drove the nominal controller since, or it is asked again at the same tick), the
    rollout is shifted and only its new steps are simulated; otherwise it is simulated
    afresh. ``c_t0 = -1`` forgets a rollout.
    """
    max_t = int(g[slots.G_MAX_STEPS])
    for e in nb.prange(keys.shape[0]):
        if not active[e]:
            out[e] = -1
            continue
        cs, cl = c_states[e], c_levels[e]
        k = t[e] - c_t0[e]
        hit = False
        if c_t0[e] >= 0 and 0 <= k < c_n[e]:  # k = 0: asked again at the same tick
            s = cs[k]
            hit = (s[0] == state[e, 0] and s[1] == state[e, 1] and s[2] == state[e, 2]
                   and s[3] == state[e, 3] and s[4] == state[e, 4] and s[5] == bias[e])
            for i in range(2 * slots.MAX_DELAY):
                hit = hit and s[6 + i] == queue[e, i]
        if hit:
            m = c_n[e] - k
            for j in range(m + 1):
                cs[j] = cs[j + k]
            for j in range(m):
                cl[j] = cl[j + k]
            c_n[e] = m
        else:
            c_n[e] = 0
            c_done[e] = False
            for i in range(5):
                cs[0, i] = state[e, i]
            cs[0, 5] = bias[e]
            for i in range(2 * slots.MAX_DELAY):
                cs[0, 6 + i] = queue[e, i]
        c_t0[e] = t[e]
        r = np.empty(angles.shape[0])
        while not c_done[e] and c_n[e] < horizon + 1:
            j = c_n[e]
            tt = t[e] + j
            if tt >= max_t:
                c_done[e] = True
                break
            level, at_goal = lookahead_step(keys[e], tt, cs[j], obstacles[e], n_obs[e], g,
                                            angles, params[e], rate[e], delay[e],
                                            traction[e], thresholds, sensed, r, cs[j + 1])
            cl[j] = level
            c_n[e] = j + 1
            if at_goal:
                c_done[e] = True
        worst = 0
        for j in range(c_n[e]):
            worst = max(worst, cl[j])
        out[e] = worst
