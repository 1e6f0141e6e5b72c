"""Simulator configuration: the world, robot, sensors, controller and scenario mix.

Every constant of the paper's section 3.5 (and 5.11 for the collision-inclusive
variant) is a field here, with the paper's value as the default where the paper
gives one. :meth:`SimConfig.from_dict` validates a plain mapping (for example a
resolved Hydra ``data`` node) and raises ``ConfigError`` (a ``ValueError``) naming the offending
field and its allowed values.

>>> cfg = SimConfig.from_dict({"n_episodes": 10})
>>> cfg.n_episodes, sorted(cfg.mix)[:2]
(10, ['aggressive', 'drift'])
>>> SimConfig.from_dict({"n_episodes": -1})
Traceback (most recent call last):
...
navfail.checks.ConfigError: data.n_episodes: must be an integer >= 1, got -1
"""

from __future__ import annotations

import contextvars
import dataclasses
import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from navfail import labels
from navfail.channels import BEAM_ANGLES_DEG, MAX_RANGE
from navfail.checks import (
    ConfigError,
    bounds,
    check_choice,
    check_fields,
    check_number,
    from_mapping,
    reject_unknown,
)
from navfail.sim import slots


@dataclass(frozen=True)
class World:
    """Arena, start/goal, obstacles and episode limits (paper section 3.5)."""

    arena_size: float = field(default=20.0, metadata=bounds(0.0, open_low=True))
    start: tuple[float, float] = (1.0, 1.0)
    goal: tuple[float, float] = (19.0, 19.0)
    n_obstacles: int = field(default=8, metadata=bounds(0.0))
    radius_min: float = field(default=0.3, metadata=bounds(0.0, open_low=True))
    radius_max: float = field(default=1.2, metadata=bounds(0.0, open_low=True))
    keepout: float = field(default=2.0, metadata=bounds(0.0))
    goal_tolerance: float = field(default=0.5, metadata=bounds(0.0, open_low=True))
    max_steps: int = field(default=500, metadata=bounds(1))
    dt: float = field(default=0.1, metadata=bounds(0.0, open_low=True))
    walls: bool = False


@dataclass(frozen=True)
class Robot:
    """Differential-drive limits."""

    v_max: float = field(default=1.5, metadata=bounds(0.0, open_low=True))
    a_max: float = field(default=1.0, metadata=bounds(0.0, open_low=True))
    omega_max: float = field(default=2.0, metadata=bounds(0.0, open_low=True))
    alpha_max: float = field(default=4.0, metadata=bounds(0.0, open_low=True))


@dataclass(frozen=True)
class Sensors:
    """Range sensors: bearings relative to the heading, and their maximum range."""

    angles_deg: tuple[float, ...] = field(default=BEAM_ANGLES_DEG,
                                          metadata=bounds(min_len=1))
    max_range: float = field(default=MAX_RANGE, metadata=bounds(0.0, open_low=True))
    clearance_sigma: float = field(default=0.1, metadata=bounds(0.0))


@dataclass(frozen=True)
class Controller:
    """Potential-field controller acting on the sensed ranges."""

    k_att: float = field(default=1.0, metadata=bounds(0.0, open_low=True))
    k_rep: float = field(default=2.5, metadata=bounds(0.0))
    k_tangential: float = field(default=1.0, metadata=bounds(0.0))
    influence: float = field(default=2.5, metadata=bounds(0.0, open_low=True))
    k_heading: float = field(default=2.0, metadata=bounds(0.0, open_low=True))
    cruise: float = field(default=0.4, metadata=bounds(0.0, open_low=True))
    slow_dist: float = field(default=2.25, metadata=bounds(0.0, open_low=True))
    stop_dist: float = field(default=0.3, metadata=bounds(0.0))
    front_half_angle_deg: float = field(default=90.0, metadata=bounds(0.0))
    bounded: bool = False
    repulsion_cap: float = field(default=2.0, metadata=bounds(0.0, open_low=True))
    drift_noise: float = field(default=0.02, metadata=bounds(0.0))


@dataclass(frozen=True)
class Scenario:
    """One operating configuration: sensing quality, drift, avoidance gain, speed."""

    sigma: float = field(default=0.05, metadata=bounds(0.0))
    dropout: float = field(default=0.0, metadata=bounds(0.0, 1.0))
    drift_rate: float = field(default=0.0, metadata=bounds(0.0))
    repulsion_scale: float = field(default=1.0, metadata=bounds(0.0))
    speed_scale: float = field(default=1.0, metadata=bounds(0.0, open_low=True))
    extra_obstacles: int = 0


@dataclass(frozen=True)
class Hazards:
    """Hazard families a clearance rule cannot see, each off by default (off: today's
    world, bit for bit). Ranges and their sources: ``docs/simulator.md``, "Hazard
    families".

    - F1 ``crossers``: ``[min, max]`` moving discs per episode crossing the start-goal
      line (pedestrians: ``crosser_radius`` m, ``crosser_speed`` m/s);
    - F2 ``glass_share``: the share of a map's obstacles that are glass, returning a
      range only within ``glass_max_incidence_deg`` of normal incidence; the clearance
      channel then comes from a virtual scan of ``clearance_rays`` rays under that rule;
    - F3 ``latency_s``: ``[min, max]`` command delay per episode (a FIFO between the
      commands and the wheels, in whole ticks), and ``traction``: ``[min, max]`` factor
      on the acceleration limits (wheel slip; 1 is a dry floor);
    - F4 ``traps``: 0, 1 or 2 templates per map on the start-goal line, each a gap pair
      (surfaces ``trap_gap`` m apart) or a U-shaped pocket (``trap_pockets``; false:
      gap pairs only);
    - C2 odometry drift, a control: the pose channels become dead reckoning with a
      heading random walk of ``odometry_heading_noise`` rad/sqrt(s) and a scale error of
      ``odometry_scale`` (its sign per episode); physics and labels keep the truth.
    """

    crossers: tuple[int, int] = (0, 0)
    crosser_radius: tuple[float, float] = (0.25, 0.35)
    crosser_speed: tuple[float, float] = (0.8, 1.4)
    glass_share: float = field(default=0.0, metadata=bounds(0.0, 1.0))
    glass_max_incidence_deg: float = field(default=15.0, metadata=bounds(0.0, 90.0))
    clearance_rays: int = field(default=72, metadata=bounds(4))
    latency_s: tuple[float, float] = (0.0, 0.0)
    traction: tuple[float, float] = (1.0, 1.0)
    traps: int = field(default=0, metadata=bounds(0, slots.TRAPS_PER_MAP))
    trap_pockets: bool = True
    trap_gap: tuple[float, float] = (0.5, 1.0)
    odometry_heading_noise: float = field(default=0.0, metadata=bounds(0.0))
    odometry_scale: float = field(default=0.0, metadata=bounds(0.0, 0.5))

    @property
    def off(self) -> bool:
        return self == Hazards()

    def check(self, prefix: str) -> None:
        """Each range ``[low, high]`` ordered and within its bounds."""
        check_fields(self, prefix)
        for name, whole, positive in (("crossers", True, False),
                                      ("crosser_radius", False, True),
                                      ("crosser_speed", False, True),
                                      ("trap_gap", False, True), ("latency_s", False, False),
                                      ("traction", False, True)):
            v = getattr(self, name)
            ok = (len(v) == 2 and all(isinstance(x, int) if whole else math.isfinite(x)
                                      for x in v) and 0 <= v[0] <= v[1])
            if not ok or (positive and v[0] <= 0):
                kind = ("integers >= 0" if whole else "numbers > 0" if positive
                        else "numbers >= 0")
                raise ConfigError(f"{prefix}.{name}: must be [low, high], {kind} with "
                                  f"low <= high, got {list(v)}")
        if self.traction[1] > 1.0:
            raise ConfigError(f"{prefix}.traction: a factor on the acceleration limits in "
                              f"(0, 1] (1: a dry floor), got {list(self.traction)}")


@dataclass(frozen=True)
class Labels:
    """Severity thresholds (metres) and the cost of each level (section 3.1)."""

    path_deviation_m: float = field(default=3.0, metadata=bounds(0.0, open_low=True))
    near_miss_m: float = field(default=0.8, metadata=bounds(0.0, open_low=True))
    collision_m: float = field(default=0.2, metadata=bounds(0.0, open_low=True))
    cost_ratio: tuple[float, float, float] = labels.DEFAULT_COSTS

    @property
    def levels(self) -> labels.CostLevels:
        """The cost of each level, the one fact metrics and calibration read."""
        return labels.CostLevels(self.cost_ratio)

    @classmethod
    def from_dict(cls, d: Mapping | None, prefix: str = "data.labels") -> Labels:
        """Validated thresholds from a config mapping (a ``labels`` block), the errors
        naming ``prefix``; recorded logs use the same rule (:mod:`navfail.data.logs`)."""
        out = from_mapping(cls, d or {}, prefix)
        out.check(prefix)
        return out

    def check(self, prefix: str) -> None:
        """Each field's bounds, collision < near-miss distance and three positive,
        non-decreasing costs."""
        check_fields(self, prefix)
        if not self.collision_m < self.near_miss_m:
            raise ConfigError(f"{prefix}: need 0 < collision_m < near_miss_m, got "
                              f"{self.collision_m}, {self.near_miss_m}")
        labels.check_costs(f"{prefix}.cost_ratio", self.cost_ratio)


def _default_scenarios() -> dict[str, Scenario]:
    return {
        "normal": Scenario(sigma=0.05),
        "noisy": Scenario(sigma=0.15),
        "drift": Scenario(sigma=0.05, drift_rate=0.015),
        "aggressive": Scenario(sigma=0.05, repulsion_scale=0.3),
        "dropout": Scenario(sigma=0.05, dropout=0.3),
        "drift_noisy": Scenario(sigma=0.15, drift_rate=0.015),
    }


def _default_mix() -> dict[str, float]:
    return {"normal": 0.40, "noisy": 0.10, "drift": 0.15, "aggressive": 0.15,
            "dropout": 0.10, "drift_noisy": 0.10}


#: How obstacle maps are drawn: a new one per episode, K shared ones, or one.
LAYOUT_MODES = ("per_episode", "shared", "fixed")
#: What the proximity features and the near-miss label see (docs/simulator.md).
SENSING_MODES = ("paper", "sensed")
#: The field prefix validation errors use ("data" from a config, "SimConfig" in code).
_PREFIX: contextvars.ContextVar[str] = contextvars.ContextVar("prefix", default="SimConfig")

#: Bump when a change to the kernels changes the simulated bytes: part of every dataset
#: fingerprint, so caches are rebuilt.
SIMULATOR_VERSION = 2

#: Fold protocols for simulated episodes: by episode (the paper's) or by map.
SIM_PROTOCOLS = ("group_kfold", "layout_kfold")


@dataclass(frozen=True)
class SimConfig:
    """The whole simulated dataset: size, physics, scenarios and their mix."""

    name: str = "sim"
    n_episodes: int = field(default=2000, metadata=bounds(1))
    layouts: str = field(default="shared", metadata=bounds(choices=LAYOUT_MODES))
    n_layouts: int = field(default=100, metadata=bounds(1))
    layout_seed: int = field(default=0, metadata=bounds(0))
    sensing: str = field(default="paper", metadata=bounds(choices=SENSING_MODES))
    world: World = field(default_factory=World)
    robot: Robot = field(default_factory=Robot)
    sensors: Sensors = field(default_factory=Sensors)
    controller: Controller = field(default_factory=Controller)
    scenarios: dict[str, Scenario] = field(default_factory=_default_scenarios)
    mix: dict[str, float] = field(default_factory=_default_mix)
    labels: Labels = field(default_factory=Labels)
    terminate_on_contact: bool = False
    hazards: Hazards = field(default_factory=Hazards)

    def __post_init__(self) -> None:
        # built directly (SimConfig(n_episodes=-1)) or by from_dict: checked either way,
        # with from_dict's field prefix when it builds the config
        self.validate(_PREFIX.get())

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], prefix: str = "data") -> SimConfig:
        """Build and validate from a mapping; unknown keys and bad values raise ConfigError."""
        d = dict(d)
        # the data settings a split or a data module reads, beside the simulator's own
        allowed = {f.name for f in dataclasses.fields(cls)} | {"cache", "kind", "windows",
                                                               "protocol", "val_fraction"}
        reject_unknown(prefix, d, allowed)
        kw: dict[str, Any] = {}
        for name in ("name", "n_episodes", "terminate_on_contact", "layouts", "n_layouts",
                     "layout_seed", "sensing"):
            if name in d:
                kw[name] = d[name]
        for name, typ in (("world", World), ("robot", Robot), ("sensors", Sensors),
                          ("controller", Controller), ("labels", Labels),
                          ("hazards", Hazards)):
            if name in d and d[name] is not None:
                kw[name] = from_mapping(typ, d[name], f"{prefix}.{name}")
        if "scenarios" in d and d["scenarios"] is not None:
            scen = d["scenarios"]
            if not isinstance(scen, Mapping):
                raise ConfigError(f"{prefix}.scenarios: must be a mapping of name -> parameters")
            kw["scenarios"] = {str(k): from_mapping(Scenario, v or {}, f"{prefix}.scenarios.{k}")
                               for k, v in scen.items()}
        if "mix" in d and d["mix"] is not None:
            mix = d["mix"]
            if not isinstance(mix, Mapping):
                raise ConfigError(f"{prefix}.mix: must be a mapping of configuration -> share")
            kw["mix"] = {str(k): check_number(f"{prefix}.mix.{k}", v) for k, v in mix.items()}
        check_choice(f"{prefix}.protocol", d.get("protocol", "group_kfold"), SIM_PROTOCOLS)
        token = _PREFIX.set(prefix)
        try:
            return cls(**kw)
        finally:
            _PREFIX.reset(token)

    def validate(self, prefix: str = "data") -> None:
        """Check every field; raise ConfigError naming the field and what is allowed."""
        check_fields(self, prefix)
        for name in ("world", "robot", "sensors", "controller"):
            check_fields(getattr(self, name), f"{prefix}.{name}")
        w = self.world
        if not w.radius_min <= w.radius_max:
            raise ConfigError(f"{prefix}.world.radius_min/radius_max: need 0 < radius_min <= "
                             f"radius_max, got {w.radius_min}, {w.radius_max}")
        for nm, pt in (("start", w.start), ("goal", w.goal)):
            if len(pt) != 2 or not all(0 <= c <= w.arena_size for c in pt):
                raise ConfigError(f"{prefix}.world.{nm}: must be [x, y] inside the arena "
                                 f"[0, {w.arena_size}], got {list(pt)}")
        if math.dist(w.start, w.goal) <= w.goal_tolerance:
            raise ConfigError(f"{prefix}.world.goal: must be more than goal_tolerance "
                             f"({w.goal_tolerance}) from the start {list(w.start)}, "
                             f"got {list(w.goal)}")
        c = self.controller
        if c.stop_dist >= c.slow_dist:
            raise ConfigError(f"{prefix}.controller.stop_dist: must be below slow_dist "
                             f"({c.slow_dist}), got {c.stop_dist}")
        for name, s in self.scenarios.items():
            p = f"{prefix}.scenarios.{name}"
            check_fields(s, p)
            if not isinstance(s.extra_obstacles, int) or w.n_obstacles + s.extra_obstacles < 0:
                raise ConfigError(f"{p}.extra_obstacles: must be an integer with "
                                 f"n_obstacles + extra_obstacles >= 0, got {s.extra_obstacles!r}")
        names = sorted(self.scenarios)
        for k, share in self.mix.items():
            if k not in self.scenarios:
                raise ConfigError(f"{prefix}.mix.{k}: unknown configuration {k!r}; "
                                 f"allowed: {', '.join(names)}")
            if not math.isfinite(share) or share < 0:
                raise ConfigError(f"{prefix}.mix.{k}: share must be a finite number >= 0, "
                                 f"got {share}")
        total = sum(self.mix.values())
        if not math.isclose(total, 1.0, abs_tol=1e-6):
            raise ConfigError(f"{prefix}.mix: shares must sum to 1, got {total:.6g} "
                             f"({', '.join(f'{k}={v}' for k, v in self.mix.items())})")
        self.labels.check(f"{prefix}.labels")
        self.hazards.check(f"{prefix}.hazards")
        ticks = self.hazards.latency_s[1] / w.dt
        if round(ticks) > slots.MAX_DELAY:
            raise ConfigError(f"{prefix}.hazards.latency_s: at most {slots.MAX_DELAY} ticks "
                              f"of {w.dt} s ({slots.MAX_DELAY * w.dt:g} s), got "
                              f"{list(self.hazards.latency_s)}")

    # ----------------------------------------------------------------- derived
    def assign_layouts(self, seed: int) -> np.ndarray:
        """Layout id of every episode.

        ``per_episode``: episode k has map k. ``shared``: each of the ``n_layouts``
        maps gets an equal share of episodes (counts differ by at most one),
        shuffled by a stream of the episode seed. ``fixed``: map 0 everywhere.
        The maps themselves come from ``layout_seed`` only (:func:`layout_keys`).
        """
        n = self.n_episodes
        if self.layouts == "per_episode":
            return np.arange(n, dtype=np.int32)
        if self.layouts == "fixed":
            return np.zeros(n, dtype=np.int32)
        ids = (np.arange(n) % self.n_layouts).astype(np.int32)
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0, 5)))
        return ids[rng.permutation(n)]

    @property
    def configuration_names(self) -> tuple[str, ...]:
        """Names of the configurations with a positive share, in mix order."""
        return tuple(k for k, v in self.mix.items() if v > 0)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready mapping (the inverse of :meth:`from_dict`); hazards appear only
        where one is on, so today's world keeps its fingerprints and caches."""
        d = json.loads(json.dumps(dataclasses.asdict(self)))
        if self.hazards.off:
            del d["hazards"]
        return d

    def fingerprint(self, seed: int) -> str:
        """Hash of everything that determines the simulated bytes (for the cache key)."""
        payload = json.dumps({"cfg": self.to_dict(), "seed": int(seed),
                              "version": SIMULATOR_VERSION}, sort_keys=True)
        return hashlib.sha256(payload.encode()).hexdigest()[:16]

    def global_vector(self) -> np.ndarray:
        """Pack the dataset-wide parameters into the kernel's float64 vector."""
        g = np.zeros(slots.G_SIZE)
        w, r, s, c = self.world, self.robot, self.sensors, self.controller
        g[slots.G_ARENA] = w.arena_size
        g[slots.G_START_X], g[slots.G_START_Y] = w.start
        g[slots.G_GOAL_X], g[slots.G_GOAL_Y] = w.goal
        g[slots.G_DT] = w.dt
        g[slots.G_MAX_STEPS] = w.max_steps
        g[slots.G_GOAL_TOL] = w.goal_tolerance
        g[slots.G_V_MAX] = r.v_max
        g[slots.G_A_MAX] = r.a_max
        g[slots.G_OMEGA_MAX] = r.omega_max
        g[slots.G_ALPHA_MAX] = r.alpha_max
        g[slots.G_MAX_RANGE] = s.max_range
        g[slots.G_K_ATT] = c.k_att
        g[slots.G_K_REP] = c.k_rep
        g[slots.G_INFLUENCE] = c.influence
        g[slots.G_K_HEADING] = c.k_heading
        g[slots.G_CRUISE] = c.cruise
        g[slots.G_SLOW_DIST] = c.slow_dist
        g[slots.G_STOP_DIST] = c.stop_dist
        g[slots.G_BOUNDED] = float(c.bounded)
        g[slots.G_REP_CAP] = c.repulsion_cap
        g[slots.G_CONTACT_DIST] = self.labels.collision_m
        g[slots.G_TERMINATE_ON_CONTACT] = float(self.terminate_on_contact)
        g[slots.G_DRIFT_NOISE] = c.drift_noise
        g[slots.G_RADIUS_MIN] = w.radius_min
        g[slots.G_RADIUS_MAX] = w.radius_max
        g[slots.G_KEEPOUT] = w.keepout
        g[slots.G_FRONT_HALF_ANGLE] = np.deg2rad(c.front_half_angle_deg)
        g[slots.G_K_TAN] = c.k_tangential
        g[slots.G_WALLS] = float(w.walls)
        g[slots.G_CLEARANCE_SIGMA] = s.clearance_sigma
        h = self.hazards
        g[slots.G_CROSSERS_MIN], g[slots.G_CROSSERS_MAX] = h.crossers
        g[slots.G_CROSSER_R_MIN], g[slots.G_CROSSER_R_MAX] = h.crosser_radius
        g[slots.G_CROSSER_V_MIN], g[slots.G_CROSSER_V_MAX] = h.crosser_speed
        g[slots.G_GLASS_SHARE] = h.glass_share
        g[slots.G_GLASS_COS] = np.cos(np.deg2rad(h.glass_max_incidence_deg))
        g[slots.G_CLEARANCE_RAYS] = h.clearance_rays
        g[slots.G_TRAPS] = float(h.traps)
        g[slots.G_TRAP_POCKETS] = float(h.trap_pockets)
        g[slots.G_GAP_MIN], g[slots.G_GAP_MAX] = h.trap_gap
        g[slots.G_DELAY_MIN], g[slots.G_DELAY_MAX] = (round(s / w.dt) for s in h.latency_s)
        g[slots.G_TRACTION_MIN], g[slots.G_TRACTION_MAX] = h.traction
        g[slots.G_ODO_HEADING] = h.odometry_heading_noise
        g[slots.G_ODO_SCALE] = h.odometry_scale
        return g

    def obstacle_rows(self, n_random: int) -> int:
        """Obstacle rows an episode with ``n_random`` map circles needs: those, the trap
        templates and the moving discs."""
        h = self.hazards
        traps = h.traps * slots.TRAP_CIRCLES
        return max(1, n_random + traps + h.crossers[1])

    def sensor_angles(self) -> np.ndarray:
        """Sensor bearings in radians."""
        return np.deg2rad(np.asarray(self.sensors.angles_deg, dtype=np.float64))

    def scenario_vector(self, name: str) -> np.ndarray:
        """Pack one configuration's parameters into the kernel's per-episode row."""
        s = self.scenarios[name]
        p = np.zeros(slots.P_SIZE)
        p[slots.P_SIGMA] = s.sigma
        p[slots.P_DROPOUT] = s.dropout
        p[slots.P_DRIFT_RATE] = s.drift_rate
        p[slots.P_REP_SCALE] = s.repulsion_scale
        p[slots.P_SPEED_SCALE] = s.speed_scale
        p[slots.P_N_OBSTACLES] = self.world.n_obstacles + s.extra_obstacles
        return p

    def assign_configurations(self, seed: int) -> np.ndarray:
        """Configuration index (into :attr:`configuration_names`) of every episode.

        Counts follow the mix exactly (largest remainder), shuffled by a stream
        of its own, so the assignment depends only on (seed, n_episodes, mix).
        """
        names = self.configuration_names
        shares = np.array([self.mix[k] for k in names])
        raw = shares * self.n_episodes
        counts = np.floor(raw).astype(np.int64)
        order = np.argsort(-(raw - counts), kind="stable")
        counts[order[: self.n_episodes - counts.sum()]] += 1
        ids = np.repeat(np.arange(len(names), dtype=np.int8), counts)
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0, 1)))
        return ids[rng.permutation(self.n_episodes)]
