"""A Gymnasium environment over the compiled step: one episode of the navigation task.

``NavigationEnv`` runs the same sensing, dynamics and labels as the batch simulator,
for users who drive the robot themselves (id ``navfail/Navigation-v0``).

**Description.** A differential-drive robot crosses a 20 x 20 m arena from the start
(1, 1) to the goal (19, 19) among circular obstacles, under one of the six operating
configurations (sensor noise, drift, dropout, aggressive repulsion, ...).

**Action space.** ``Box([0, -omega_max], [v_max, omega_max], (2,), float32)``: the
commanded linear speed ``v`` (m/s) and turn rate ``omega`` (rad/s). The built-in
potential-field controller's command is :meth:`NavigationEnv.controller_command`; the
:class:`Autopilot` wrapper lets it drive.

**Observation space.** ``Box((9,), float32)``: the five noisy range readings (m, no echo
at the maximum range), then ``v``, ``omega``, the distance to the goal (m) and its
bearing relative to the heading (rad). Every bound is finite but the distance's upper
one: without walls (the default world) nothing keeps the robot inside the arena, so no
finite bound holds for every episode.

**Reward.** Progress towards the goal this step (m).

**Cost.** As in Safety-Gymnasium, consequence costs are separate per-step signals in
``info``, never folded into the reward: ``cost`` (path deviation 1, near-miss 5,
collision 25 under the paper's ratio), ``severity`` (0-3) and ``cost_path_deviation``,
``cost_near_miss``, ``cost_collision``.

**Starting state.** At the start, heading to the goal, at rest; the map and noise streams
are those of episode ``k`` of the env's seed (``k`` counts resets, or
``options={"episode": k}``), as the batch simulator's episode ``k``.

**Episode end.** Terminated at the goal (within the goal tolerance) or, with
``terminate_on_contact``, at contact; truncated at the config's ``max_steps`` (the
episode's ``max_steps`` states, the reset's included: ``max_steps - 1`` steps), which is
``env.spec.max_episode_steps`` under ``gymnasium.make``. With a config of another limit,
give ``gymnasium.make`` that limit too (``max_episode_steps=cfg.world.max_steps - 1``):
its time limit wraps the env from outside, so the env cannot see a shorter one.

**Arguments.** ``cfg`` (a :class:`~navfail.sim.SimConfig`), ``configuration`` (one of
its operating configurations), ``seed`` and ``render_mode`` (``None`` or
``"rgb_array"``: a top-down image of the arena).

**Version history.** v0: the first version.

>>> env = NavigationEnv(seed=0)
>>> obs, info = env.reset()
>>> obs.shape
(9,)
>>> obs, reward, terminated, truncated, info = env.step(env.controller_command())
>>> sorted(k for k in info if k.startswith("cost"))
['cost', 'cost_collision', 'cost_near_miss', 'cost_path_deviation']
"""

from __future__ import annotations

from typing import Any

import numpy as np

from navfail import labels
from navfail.checks import ConfigError, check_int, reject_unknown
from navfail.sim import kernels, slots
from navfail.sim.rng import episode_keys, layout_keys
from navfail.sim.scenarios import SimConfig

try:  # Gymnasium is an optional extra: subclass its Env when it is there.
    import gymnasium as _gym
    from gymnasium import spaces as _spaces

    _Base: Any = _gym.Env
except ImportError:  # pragma: no cover - exercised only without the extra
    _gym = None
    _spaces = None
    _Base = object


RENDER_MODES = ("rgb_array",)


class NavigationEnv(_Base):
    """One episode of the navigation task, stepped by the caller (module docstring)."""

    metadata: dict[str, Any] = {"render_modes": list(RENDER_MODES), "render_fps": 10}  # noqa: RUF012

    def __init__(self, cfg: SimConfig | None = None, configuration: str | None = None,
                 seed: int = 0, render_mode: str | None = None) -> None:
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ConfigError(f"render_mode: unknown {render_mode!r}; allowed: None, "
                              f"{', '.join(RENDER_MODES)}")
        self.render_mode = render_mode
        self.cfg = cfg or SimConfig()
        self.metadata = {**type(self).metadata, "render_fps": round(1.0 / self.cfg.world.dt)}
        self._set_configuration(configuration or self.cfg.configuration_names[0])
        self._g = self.cfg.global_vector()
        self._angles = self.cfg.sensor_angles()
        self._seed = check_int("seed", seed, low=0)
        self._episode = -1
        self._key = None  # set by reset
        n = len(self._angles)
        rmax = self.cfg.sensors.max_range
        if _spaces is not None:
            hi = np.array([rmax] * n + [self.cfg.robot.v_max, self.cfg.robot.omega_max,
                                        np.inf, np.pi], dtype=np.float32)
            lo = np.array([0.0] * n + [0.0, -self.cfg.robot.omega_max, 0.0, -np.pi],
                          dtype=np.float32)
            self.observation_space = _spaces.Box(lo, hi, dtype=np.float32)
            self.action_space = _spaces.Box(
                np.array([0.0, -self.cfg.robot.omega_max], dtype=np.float32),
                np.array([self.cfg.robot.v_max, self.cfg.robot.omega_max], dtype=np.float32),
                dtype=np.float32)

    def _set_configuration(self, name: str) -> None:
        if name not in self.cfg.scenarios:
            raise ConfigError(f"configuration: unknown {name!r}; allowed: "
                             f"{', '.join(sorted(self.cfg.scenarios))}")
        self.configuration = name
        self._p = self.cfg.scenario_vector(name)

    def reset(self, *, seed: int | None = None, options: dict | None = None
              ) -> tuple[np.ndarray, dict]:
        """Start a new episode (episode ``k`` of the env's seed, ``k`` counting resets).

        ``options={"episode": k, "configuration": name}`` picks the episode index
        (its obstacles and random stream) and the operating configuration.
        """
        if seed is not None:
            self._seed = check_int("seed", seed, low=0)
            self._episode = -1
        if _gym is not None:  # seeds Gymnasium's np_random (navfail's own streams are keyed)
            super().reset(seed=seed)
        if options is not None and not isinstance(options, dict):
            raise ConfigError(f"options: must be a dict, got {type(options).__name__}")
        options = dict(options or {})
        reject_unknown("options", options, ("episode", "configuration"))
        if "configuration" in options:
            self._set_configuration(options["configuration"])
        self._episode = (check_int("options.episode", options["episode"], low=0)
                         if "episode" in options else self._episode + 1)
        self._key = episode_keys(self._seed, np.array([self._episode]))[0]  # np.uint64
        self.layout = self._layout_of(self._episode)
        lkey = (self._key if self.cfg.layouts == "per_episode"
                else layout_keys(self.cfg.layout_seed, np.array([self.layout]))[0])
        n_max = int(self._p[slots.P_N_OBSTACLES])
        self._world = np.zeros((self.cfg.obstacle_rows(n_max), slots.O_SIZE))
        _, self._n_obs = kernels.build_world(self._key, lkey, self._g, n_max, self._world)
        g = self._g
        self.x, self.y = g[slots.G_START_X], g[slots.G_START_Y]
        self.theta = float(np.arctan2(g[slots.G_GOAL_Y] - self.y, g[slots.G_GOAL_X] - self.x))
        self.v = self.omega = self._bias = 0.0
        self._rate = kernels.drift_rate(self._key, g, self._p)
        self._delay, self._traction = kernels.episode_dynamics(self._key, g)
        self._queue = np.zeros(2 * slots.MAX_DELAY)  # hazard F3: commands in flight
        self._scale = kernels.odometry_scale(self._key, g)
        self._odo = np.array([self.x, self.y, 0.0])  # control C2: odometry
        self.t = 0
        self._readings = np.zeros(len(self._angles))
        self._sense()
        return self._obs(), self._info()

    def _layout_of(self, episode: int) -> int:
        """The map of episode ``episode``: as in the batch simulator for the dataset's
        episodes; beyond them, shared maps repeat in turn."""
        if self.cfg.layouts == "per_episode":
            return episode
        if self.cfg.layouts == "fixed":
            return 0
        if episode < self.cfg.n_episodes:
            return int(self.cfg.assign_layouts(self._seed)[episode])
        return episode % self.cfg.n_layouts

    def _sense(self) -> None:
        self._visible = kernels.sense(self._key, self.t, self.x, self.y, self.theta,
                                      self._world, self._n_obs, self._g, self._angles,
                                      self._p[slots.P_SIGMA], self._p[slots.P_DROPOUT],
                                      self._readings)
        self._d_obs = kernels.min_surface_distance(self.x, self.y, self._world, self._n_obs,
                                                   self._g)
        self._clearance = kernels.noisy_clearance(
            self._key, self.t, kernels.sensed_clearance(self.x, self.y, self._world,
                                                        self._n_obs, self._g, self._d_obs),
            self._g, self._p[slots.P_SIGMA])

    @property
    def obstacles(self) -> np.ndarray:
        """The obstacle circles now, ``(rows, 3)``: centre and radius (moving discs where
        they are at this tick)."""
        return self._world[:, :3]

    @property
    def readings(self) -> np.ndarray:
        """The current noisy range readings (a copy)."""
        return self._readings.copy()

    @property
    def clearance(self) -> float:
        """The current noisy clearance channel (``sensing: paper``)."""
        return float(self._clearance)

    def state_vector(self) -> np.ndarray:
        """The current step in the monitor's channel order: x, y, theta, v, omega, ranges,
        and the clearance channel when the dataset's sensing is ``paper``."""
        extra = [self._clearance] if self.cfg.sensing == "paper" else []
        return np.concatenate([self.pose, [self.v, self.omega], self._readings,
                               extra]).astype(np.float32)

    @property
    def pose(self) -> tuple[float, float, float]:
        """The pose channels: the true pose, or odometry where it errs (control C2)."""
        if not kernels.odometry_on(self._g):
            return self.x, self.y, self.theta
        return (float(self._odo[0]), float(self._odo[1]),
                float(kernels.wrap_angle(self.theta + self._odo[2])))

    def controller_command(self) -> tuple[float, float]:
        """What the built-in potential-field controller would command now."""
        return kernels.controller(self._readings, self.x, self.y, self.theta, self._g,
                                  self._angles, self._p[slots.P_REP_SCALE],
                                  self._p[slots.P_SPEED_SCALE])

    def _goal(self) -> tuple[float, float]:
        dx, dy = self._g[slots.G_GOAL_X] - self.x, self._g[slots.G_GOAL_Y] - self.y
        return float(np.hypot(dx, dy)), float(kernels.wrap_angle(np.arctan2(dy, dx) - self.theta))

    def _obs(self) -> np.ndarray:
        d, b = self._goal()
        return np.concatenate([self._readings, [self.v, self.omega, d, b]]).astype(np.float32)

    def _info(self) -> dict[str, Any]:
        d_obs = self._d_obs
        dev = kernels.path_deviation(self.x, self.y, self._g)
        level = int(labels.severity_for(self.cfg, np.array(d_obs), np.array(dev),
                                        np.array(self._visible)))
        cost = float(labels.cost_of(np.array(level), self.cfg.labels.cost_ratio))
        return {"severity": level, "cost": cost,
                "cost_path_deviation": cost if level == labels.PATH_DEVIATION else 0.0,
                "cost_near_miss": cost if level == labels.NEAR_MISS else 0.0,
                "cost_collision": cost if level == labels.COLLISION else 0.0,
                "min_distance": float(d_obs), "path_deviation": float(dev),
                "pose": (self.x, self.y, self.theta), "step": self.t}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        """Apply the commanded (v, omega), advance one dt."""
        if self._key is None:
            raise ConfigError("step: call reset() first to start an episode")
        if action is None:
            raise ConfigError("action: must be two finite numbers (v, omega), got None; to "
                              "let the built-in controller drive, pass "
                              "env.controller_command() or wrap the env in Autopilot")
        try:
            a = np.asarray(action, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            a = np.zeros(0)
        if a.shape != (2,) or not np.all(np.isfinite(a)):
            raise ConfigError(f"action: must be two finite numbers (v, omega), got {action!r}")
        v_cmd, w_cmd = float(a[0]), float(a[1])
        d_before, _ = self._goal()
        self._bias = kernels.drift_step(self._key, self.t, self._bias, self._rate, self._g)
        va, wa = kernels.delay_command(self._queue, self._delay, v_cmd, w_cmd)
        x0, y0 = self.x, self.y
        self.x, self.y, self.theta, self.v, self.omega = kernels.integrate(
            self.x, self.y, self.theta, self.v, self.omega, va, wa + self._bias, self._g,
            self._traction)
        if kernels.odometry_on(self._g):
            kernels.odometry_step(self._key, self.t, self._odo, self.x - x0, self.y - y0,
                                  self._scale, self._g)
        self.t += 1
        self._sense()
        d_after, _ = self._goal()
        info = self._info()
        terminated = d_after < self._g[slots.G_GOAL_TOL] or (
            self.cfg.terminate_on_contact and info["severity"] == labels.COLLISION)
        truncated = not terminated and self.t >= int(self._g[slots.G_MAX_STEPS]) - 1
        return self._obs(), d_before - d_after, bool(terminated), bool(truncated), info


    def render(self) -> np.ndarray | None:
        """``render_mode="rgb_array"``: a top-down ``(400, 400, 3)`` uint8 image of the
        arena (obstacles grey, the start-goal line and the goal green, the robot blue with
        its heading); ``None`` without a render mode."""
        if self.render_mode is None:
            return None
        if self._key is None:
            raise ConfigError("render: call reset() first to start an episode")
        return draw_arena(self._g[slots.G_ARENA], self._world[:self._n_obs, :3],
                          (self._g[slots.G_START_X], self._g[slots.G_START_Y]),
                          (self._g[slots.G_GOAL_X], self._g[slots.G_GOAL_Y]),
                          (self.x, self.y, self.theta))


def draw_arena(arena: float, obstacles: np.ndarray, start: tuple[float, float],
               goal: tuple[float, float], pose: tuple[float, float, float],
               size: int = 400) -> np.ndarray:
    """A top-down image of the arena, NumPy only (y up)."""
    px = size / float(arena)
    c = (np.arange(size) + 0.5) / px
    X, Y = np.meshgrid(c, c[::-1])
    img = np.full((size, size, 3), 255, dtype=np.uint8)
    for ox, oy, r in np.asarray(obstacles, dtype=np.float64).reshape(-1, 3):
        img[(X - ox) ** 2 + (Y - oy) ** 2 <= r * r] = (128, 128, 128)
    (sx, sy), (gx, gy) = start, goal
    d = np.abs((gy - sy) * X - (gx - sx) * Y + gx * sy - gy * sx) / np.hypot(gx - sx, gy - sy)
    img[d <= 0.6 / px] = (140, 200, 140)
    img[(X - gx) ** 2 + (Y - gy) ** 2 <= 0.3 ** 2] = (0, 160, 0)
    x, y, th = pose
    img[(X - x) ** 2 + (Y - y) ** 2 <= 0.25 ** 2] = (30, 60, 220)
    for t in np.linspace(0.0, 0.5, 12):
        i = int((arena - (y + t * np.sin(th))) * px)
        j = int((x + t * np.cos(th)) * px)
        if 0 <= i < size and 0 <= j < size:
            img[max(i - 1, 0):i + 2, max(j - 1, 0):j + 2] = (220, 40, 40)
    return img


class _PlainWrapper:  # pragma: no cover - used only without Gymnasium
    def __init__(self, env: NavigationEnv) -> None:
        self.env = env

    @property
    def unwrapped(self) -> NavigationEnv:
        return self.env

    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict]:
        return self.env.reset(**kwargs)


class Autopilot(_gym.Wrapper if _gym is not None else _PlainWrapper):
    """The built-in potential-field controller drives: ``step()`` takes no command (an
    action given is ignored) and applies :meth:`NavigationEnv.controller_command`, as the
    batch simulator's episodes do.

    >>> env = Autopilot(NavigationEnv(seed=0))
    >>> obs, info = env.reset()
    >>> obs, reward, terminated, truncated, info = env.step()
    """

    def step(self, action: Any = None) -> tuple[np.ndarray, float, bool, bool, dict]:
        if action is not None:
            raise ConfigError("action: the Autopilot drives with the built-in controller; "
                              "call step() with no action, or step the unwrapped env")
        base = self.env.unwrapped
        return self.env.step(np.array(base.controller_command()))


#: Gymnasium id: ``gymnasium.make("navfail/Navigation-v0", seed=0)`` after importing this
#: module, or, with no import, ``gymnasium.make("navfail.sim.env:navfail/Navigation-v0")``
#: (Gymnasium 1.x has no plugin entry points: the module-qualified id imports the
#: module that registers it). Keyword arguments go to :class:`NavigationEnv`.
ENV_ID = "navfail/Navigation-v0"
if _gym is not None and ENV_ID not in _gym.registry:
    _gym.register(id=ENV_ID, entry_point="navfail.sim.env:NavigationEnv",
                  max_episode_steps=SimConfig().world.max_steps - 1)
