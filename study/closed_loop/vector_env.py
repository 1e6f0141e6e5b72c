"""Many episodes of the navigation task stepped in lockstep (one compiled call per tick).

:class:`VectorNavigation` holds the state of ``n`` episodes and advances all of
those still running by one control tick per :meth:`~VectorNavigation.step`, with
per-episode commands. It calls the very scalar kernels that
:class:`~navfail.sim.env.NavigationEnv` and the batch simulator use, so episode
``k`` follows exactly the trajectory it has when stepped alone (tested). A
closed loop scores all episodes' windows with one batched monitor call per tick
instead of one call per episode and tick.

>>> from navfail.sim import SimConfig
>>> venv = VectorNavigation(SimConfig.from_dict({"n_episodes": 4}), seed=0)
>>> rows, cmd = venv.reset()
>>> rows.shape, cmd.shape
((4, 11), (4, 2))
>>> severity, done = venv.step(cmd[:, 0], cmd[:, 1])
>>> severity.shape, bool(done.any())
((4,), False)
"""

from __future__ import annotations

import numpy as np

from navfail import labels
from navfail.checks import ConfigError, check_int
from navfail.sim import kernels, slots
from navfail.sim.rng import episode_keys, layout_keys
from navfail.sim.scenarios import SimConfig


class VectorNavigation:
    """Episodes ``episodes`` (default ``0 .. n_episodes-1``) of dataset ``(cfg, seed)``.

    Configurations and maps are those of the batch simulator for the same
    ``(cfg, seed)``; ``configurations`` overrides the configuration names.
    """

    def __init__(self, cfg: SimConfig, seed: int, episodes: np.ndarray | None = None,
                 configurations: list[str] | None = None, share_histories: bool = True,
                 command_channels: bool = False) -> None:
        check_int("seed", seed, low=0)
        self.cfg = cfg
        self.seed = int(seed)
        ids = np.arange(cfg.n_episodes) if episodes is None else np.asarray(episodes)
        if ids.ndim != 1 or ids.size == 0 or ids.min() < 0 or ids.max() >= cfg.n_episodes:
            raise ConfigError(f"episodes: need indices in [0, {cfg.n_episodes}), got {ids!r}")
        self.episodes = ids.astype(np.int64)
        names = cfg.configuration_names
        if configurations is None:
            conf = [names[c] for c in cfg.assign_configurations(seed)[self.episodes]]
        else:
            conf = list(configurations)
            bad = [c for c in conf if c not in cfg.scenarios]
            if len(conf) != len(ids) or bad:
                raise ConfigError(f"configurations: need one known name per episode; allowed: "
                                 f"{', '.join(sorted(cfg.scenarios))}")
        self.configurations = conf
        self.params = np.stack([cfg.scenario_vector(c) for c in conf])
        self.g = cfg.global_vector()
        self.angles = cfg.sensor_angles()
        self.n = len(ids)
        self.keys = episode_keys(seed, self.episodes)
        self.layout = cfg.assign_layouts(seed)[self.episodes]
        self._lkeys = (self.keys if cfg.layouts == "per_episode"
                       else layout_keys(cfg.layout_seed, self.layout))
        self.clearance_channel = cfg.sensing == "paper"
        #: whether a row ends with the last command sent (cmd_v, cmd_omega)
        self.command_channels = bool(command_channels)
        self._ahead_h: int | None = None  # the horizon of the kept rollouts (lookahead)
        self.share_histories = bool(share_histories)
        self._start_lineage = np.arange(self.n)
        if self.share_histories:  # rows of one episode and configuration start alike
            _, first, inv = np.unique(
                np.stack([self.episodes, np.unique(conf, return_inverse=True)[1].ravel()], 1),
                axis=0, return_index=True, return_inverse=True)
            self._start_lineage = first[inv.ravel()].astype(np.int64)
        self.lineage = self._start_lineage.copy()

    @property
    def n_channels(self) -> int:
        """Channels of a monitor row: pose, velocities, ranges (and clearance, and the
        commands)."""
        return 5 + len(self.angles) + int(self.clearance_channel) \
            + 2 * int(self.command_channels)

    def reset(self) -> tuple[np.ndarray, np.ndarray]:
        """Start every episode; returns the monitor rows ``(n, C)`` and the controller's
        commands ``(n, 2)`` at step 0."""
        n, g = self.n, self.g
        n_max = self.cfg.obstacle_rows(int(self.params[:, slots.P_N_OBSTACLES].max()))
        self.obstacles = np.zeros((n, n_max, slots.O_SIZE))
        self.n_obs = np.zeros(n, dtype=np.int64)
        self.rate = np.zeros(n)
        self.delay = np.zeros(n, dtype=np.int64)  # hazard F3: commands in flight
        self.traction = np.ones(n)
        self.scale = np.zeros(n)  # control C2: the odometry's scale error
        for e in range(n):
            self.delay[e], self.traction[e] = kernels.episode_dynamics(self.keys[e], g)
            self.scale[e] = kernels.odometry_scale(self.keys[e], g)
            _, self.n_obs[e] = kernels.build_world(
                self.keys[e], self._lkeys[e], g, int(self.params[e, slots.P_N_OBSTACLES]),
                self.obstacles[e])
            self.rate[e] = kernels.drift_rate(self.keys[e], g, self.params[e])
        self.state = np.zeros((n, 5))
        self.state[:, 0], self.state[:, 1] = g[slots.G_START_X], g[slots.G_START_Y]
        self.state[:, 2] = np.arctan2(g[slots.G_GOAL_Y] - g[slots.G_START_Y],
                                      g[slots.G_GOAL_X] - g[slots.G_START_X])
        self.bias = np.zeros(n)
        self.queue = np.zeros((n, 2 * slots.MAX_DELAY))
        self.odo = np.zeros((n, 3))  # odometry: x, y, heading error
        self.odo[:, :2] = self.state[:, :2]
        self.t = np.zeros(n, dtype=np.int64)
        self.active = np.ones(n, dtype=np.bool_)
        self.terminated = np.zeros(n, dtype=np.bool_)  # ended by goal or contact
        self.readings = np.zeros((n, len(self.angles)))
        self.visible = np.zeros(n)
        self.d_obs = np.zeros(n)
        self.clearance = np.zeros(n)
        self.cmd = np.zeros((n, 2))
        self.sent = np.zeros((n, 2))  # the last command sent: none yet, at rest
        self.lineage = self._start_lineage.copy()
        self.forget_lookahead()
        with kernels.torch_threads_kept():  # the first parallel kernel of a vector env
            self._sense(self.active)
        return self.rows(), self.cmd.copy()

    def _sense(self, which: np.ndarray) -> None:
        kernels.sense_batch(self.keys, self.t, self.state, self.obstacles, self.n_obs, self.g,
                            self.angles, self.params, which, self.readings,
                            self.visible, self.d_obs, self.clearance, self.cmd)

    def distinct(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(heads, inverse)``: the distinct histories among ``rows`` (each named by the
        lowest row that has it, :attr:`lineage`) and, for each of ``rows``, its place in
        ``heads``, so that ``f(heads)[inverse]`` is ``f(rows)`` for any function of the
        history (window features, a monitor's probability)."""
        lin = self.lineage[np.asarray(rows)]
        mark = np.zeros(self.n, np.bool_)  # linear in the rows, not a sort
        mark[lin] = True
        heads = np.flatnonzero(mark)
        place = np.empty(self.n, np.int64)
        place[heads] = np.arange(len(heads))
        return heads, place[lin]

    def _split_lineages(self, v: np.ndarray, w: np.ndarray, rows: np.ndarray) -> None:
        """Rows (of ``rows``) commanded otherwise than their lineage's lowest row start
        lineages of their own: one per (old lineage, command), named by its lowest row."""
        lin = self.lineage
        vb, wb = v.view(np.int64), w.view(np.int64)  # bits: 0.0 and -0.0 differ
        off = rows[(vb[rows] != vb[lin[rows]]) | (wb[rows] != wb[lin[rows]])]
        if len(off):
            _, first, inv = np.unique(np.stack([lin[off], vb[off], wb[off]], 1), axis=0,
                                      return_index=True, return_inverse=True)
            lin[off] = off[first][inv.ravel()]

    def rows(self) -> np.ndarray:
        """The current step of every episode in the monitor's channel order (float32)."""
        extra = [self.clearance[:, None]] if self.clearance_channel else []
        if self.command_channels:
            extra.append(self.sent)
        return np.concatenate([self.pose(), self.state[:, 3:], self.readings, *extra],
                              axis=1).astype(np.float32)

    def pose(self) -> np.ndarray:
        """The pose channels ``(n, 3)``: the true pose, or odometry where it errs (C2)."""
        if not kernels.odometry_on(self.g):
            return self.state[:, :3]
        th = (self.state[:, 2] + self.odo[:, 2] + np.pi) % (2.0 * np.pi) - np.pi
        return np.column_stack([self.odo[:, :2], th])

    def lookahead(self, horizon: int, mask: np.ndarray | None = None) -> np.ndarray:
        """Worst severity each running episode (of ``mask``, by default all) would meet in
        the next ``horizon`` steps under the nominal controller (-1 for ended episodes):
        the oracle's knowledge. Each episode's last rollout is kept and reused while the
        episode drives along it, so a tick usually simulates one new step, not
        ``horizon``; the answer is the same (:func:`~navfail.sim.kernels.lookahead_batch`).
        """
        lb = self.cfg.labels
        horizon = int(horizon)
        if self._ahead_h != horizon:  # none kept yet, or rollouts of another length
            self._ahead_h = horizon
            self._ahead = (np.full(self.n, -1, np.int64), np.zeros(self.n, np.int64),
                           np.zeros(self.n, np.bool_),
                           np.zeros((self.n, horizon + 2, slots.S_SIZE)),
                           np.zeros((self.n, horizon + 1), np.int64))
        out = np.zeros(self.n, dtype=np.int64)
        which = self.active if mask is None else self.active & np.asarray(mask, np.bool_)
        rows = np.flatnonzero(which)
        heads = np.zeros(self.n, np.bool_)  # one rollout per distinct history
        heads[self.lineage[rows]] = True
        kernels.lookahead_batch(self.keys, self.t, self.state, self.bias, self.rate,
                                self.queue, self.delay, self.traction, self.obstacles,
                                self.n_obs, self.g, self.angles, self.params, heads, horizon,
                                np.array([lb.path_deviation_m, lb.near_miss_m, lb.collision_m]),
                                self.cfg.sensing == "sensed", *self._ahead, out)
        out[rows] = out[self.lineage[rows]]
        out[~which] = -1
        return out

    def forget_lookahead(self) -> None:
        """Drop every kept rollout: the next :meth:`lookahead` simulates each afresh."""
        self._ahead_h = None

    def commands(self) -> np.ndarray:
        """What the built-in controller commands now, ``(n, 2)`` (v, omega)."""
        return self.cmd.copy()

    def commands_of(self, g: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """What another controller (global vector ``g``, e.g. the primary study's
        controller, nominal gains) commands now for the episodes in ``mask``; the rows of
        the others are zero."""
        out = np.zeros((self.n, 2))
        kernels.command_batch(self.state, self.readings, g, self.angles,
                              np.asarray(mask, dtype=np.bool_), out)
        return out

    def step(self, v_cmd: np.ndarray, w_cmd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance the running episodes by one tick with commands ``(v, omega)``.

        Returns the severity level reached by each episode (-1 for episodes that had
        already ended) and ``done`` (this step ended the episode: goal, contact where
        the dataset terminates on contact, or the step limit, as the environment).
        """
        v = np.ascontiguousarray(v_cmd, dtype=np.float64).reshape(self.n)
        w = np.ascontiguousarray(w_cmd, dtype=np.float64).reshape(self.n)
        if not (np.isfinite(v[self.active]).all() and np.isfinite(w[self.active]).all()):
            raise ConfigError("v_cmd / w_cmd: commands of running episodes must be finite")
        was = self.active.copy()
        run = np.flatnonzero(was)
        self.sent[run, 0], self.sent[run, 1] = v[run], w[run]
        if self.share_histories:
            self._split_lineages(v, w, run)
        lead = self.lineage[run] == run
        heads, follow = run[lead], run[~lead]
        sim = np.zeros(self.n, np.bool_)
        sim[heads] = True
        kernels.advance_batch(self.keys, self.t, self.state, self.bias, self.rate, self.g, v, w,
                              sim, self.queue, self.delay, self.traction, self.odo, self.scale)
        self._sense(sim)
        if len(follow):  # the same inputs, the same bytes: copied, not simulated
            src = self.lineage[follow]
            for a in (self.t, self.state, self.bias, self.queue, self.odo, self.readings,
                      self.visible, self.d_obs, self.clearance, self.cmd):
                a[follow] = a[src]
        x, y = self.state[:, 0], self.state[:, 1]
        sx, sy, gx, gy = (self.g[i] for i in (slots.G_START_X, slots.G_START_Y, slots.G_GOAL_X,
                                              slots.G_GOAL_Y))
        dev = np.abs((gx - sx) * (y - sy) - (gy - sy) * (x - sx)) / np.hypot(gx - sx, gy - sy)
        sev = labels.severity_for(self.cfg, self.d_obs, dev, self.visible).astype(np.int64)
        term = np.hypot(gx - x, gy - y) < self.g[slots.G_GOAL_TOL]
        if self.cfg.terminate_on_contact:
            term |= sev == labels.COLLISION
        trunc = self.t >= int(self.g[slots.G_MAX_STEPS]) - 1
        done = was & (term | trunc)
        self.terminated[was] = term[was]
        self.active = was & ~done
        sev[~was] = -1
        return sev, done
