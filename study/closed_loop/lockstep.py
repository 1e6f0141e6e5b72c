"""The closed loop in lockstep: every episode of every condition advances one tick per call.

A *condition* is an alert source (no monitor, the response always on, a monitor (a
network, a hand rule or a tree ensemble) at a frozen threshold, or the privileged
oracle) plus a response :class:`Policy`. :func:`run_conditions` drives the episodes of
many conditions together in one :class:`~study.closed_loop.vector_env.VectorNavigation`
(each condition its own copy of the same episodes): per tick, one physics step for all,
one update of the window features for all, and one batched call per monitor over the
rows of every condition it serves. For the same seeds each condition reproduces the
step-by-step loop of :func:`tests.oracles.closed_loop_step.run_episode`
(tested), many times faster (``python -m benchmarks closed_loop``). Feature monitors
are scored from :class:`~study.closed_loop.batch_features.BatchWindowStatistics`; a
raw-window monitor with one batched TorchScript call per tick.
"""

from __future__ import annotations

import contextlib
import copy
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import torch

from navfail import labels
from navfail.checks import ConfigError, check_int, check_number, check_threshold
from navfail.features import feature_names
from navfail.monitor.incremental import extractor_settings
from navfail.sim.scenarios import SimConfig
from study.closed_loop.batch_features import BatchWindowStatistics
from study.closed_loop.vector_env import VectorNavigation

POLICIES = ("scale", "stop_rotate", "graded", "fallback")


@dataclass(frozen=True)
class Policy:
    """How the robot responds to its monitor.

    ``scale``: commanded speed times ``speed_scale`` while the alert is on;
    ``stop_rotate``: speed 0 (turning as commanded) while it is on; ``graded``:
    speed times ``1 - (1 - speed_scale) * min(p / threshold, 1)`` for the predicted
    probability ``p`` (smooth, no alert state; learned monitors only); ``fallback``:
    while it is on, the commands of the primary study's controller (unbounded
    repulsion, full vortex, braking from 2.25 m to a stop at 0.3 m: ``SimConfig()``'s
    controller, nominal gains) replace the robot's own, a change of path rather than
    of speed (``speed_scale`` unused). The alert
    comes on after ``on_ticks`` consecutive ticks above the threshold and goes
    off after ``off_ticks`` consecutive ticks below it (debounce; 1 and 1: none).
    """

    mode: str = "scale"
    speed_scale: float = 0.3
    on_ticks: int = 1
    off_ticks: int = 1

    def __post_init__(self) -> None:
        if self.mode not in POLICIES:
            raise ConfigError(f"policy.mode: unknown {self.mode!r}; allowed: "
                             f"{', '.join(POLICIES)}")
        check_number("policy.speed_scale", self.speed_scale, 0.0, 1.0)
        for name in ("on_ticks", "off_ticks"):
            check_int(f"policy.{name}", getattr(self, name), low=1)

    @property
    def label(self) -> str:
        deb = "" if (self.on_ticks, self.off_ticks) == (1, 1) else \
            f", debounce {self.on_ticks}/{self.off_ticks}"
        speed = "" if self.mode in ("stop_rotate", "fallback") else f" x{self.speed_scale:g}"
        return f"{self.mode}{speed}{deb}"


class Tick:
    """What every alert source reads at one tick: the environment, this tick's rows and
    running episodes, and the window features (or raw windows) of every row, updated once
    per tick for all sources that registered them."""

    def __init__(self, venv: VectorNavigation) -> None:
        self.venv = venv
        self._stats: dict[tuple, BatchWindowStatistics] = {}
        self._features: dict[tuple, np.ndarray] = {}
        self._width: dict[tuple, int] = {}
        self._rings: dict[int, np.ndarray] = {}
        self.count = 0
        self.rows = np.zeros((venv.n, venv.n_channels), dtype=np.float32)
        self.active = np.ones(venv.n, dtype=bool)

    def register_features(self, settings: dict) -> tuple:
        """The key of the window features with ``settings``
        (:func:`~navfail.monitor.incremental.extractor_settings`), kept from now on."""
        key = tuple(sorted(settings.items()))
        if key not in self._stats:
            if settings.get("command") and not self.venv.command_channels:
                raise ConfigError("the monitor reads the command channels; drive it in an "
                                  "environment whose rows carry them (command_channels)")
            self._stats[key] = BatchWindowStatistics(self.venv.n, **settings)
            self._width[key] = len(feature_names(bool(settings.get("command", False)),
                                                 int(settings.get("history", 0))))
        return key

    def register_raw(self, window: int) -> None:
        """Keep the last ``window`` rows of every episode from now on."""
        self._rings.setdefault(int(window), np.zeros((self.venv.n, int(window),
                                                     self.venv.n_channels), np.float32))

    def advance(self, rows: np.ndarray, active: np.ndarray) -> None:
        """One tick: every buffer moves (one contiguous copy, cheaper than a masked one;
        an ended episode is never scored again, so its buffer may hold anything)."""
        self.rows, self.active = rows, active
        self.count += 1
        self._features = {}
        for st in self._stats.values():
            st.push(st.clean(rows))
        for ring in self._rings.values():
            ring[:, :-1] = ring[:, 1:]
            ring[:, -1] = rows

    def features(self, key: tuple) -> np.ndarray | None:
        """The window features of every running episode's row (float32; the rows of ended
        episodes are left at zero, never scored), or None until a window is full (all
        episodes start together, so every window fills at the same tick)."""
        st = self._stats[key]
        if not st.ready:
            return None
        if key not in self._features:
            live = np.flatnonzero(self.active)
            out = np.zeros((self.venv.n, self._width[key]), dtype=np.float32)
            if len(live):  # computed once per distinct history, copied to its copies
                heads, inverse = self.venv.distinct(live)
                out[live] = st.features(heads if len(heads) < self.venv.n else None)[inverse]
            self._features[key] = out
        return self._features[key]

    def raw(self, window: int) -> np.ndarray | None:
        """The last ``window`` rows of every episode, or None until they exist."""
        return self._rings[window] if self.count >= window else None


class AlertSource:
    """Per tick, a probability for each row it serves (``idx``); a condition alerts where it
    is at or above the condition's threshold. The base class never alerts (no monitor)."""

    kind = "none"
    name = "no monitor"
    threshold = 0.5
    #: whether the probability is graded (a ``graded`` response needs one)
    graded = False
    #: whether the probabilities depend on the step limit (a look-ahead that stops there)
    sees_limit = False
    #: whether it reads the command channels (the drive's rows then carry them)
    reads_commands = False

    @property
    def scorer(self) -> AlertSource:
        """The source whose probabilities this one reads: itself, or the source it was
        derived from at another threshold (:meth:`at`); sources that share a scorer share
        one batched call per tick."""
        return self.__dict__.get("_scorer", self)

    def at(self, threshold: float, name: str) -> AlertSource:
        """This source at another threshold, sharing its probabilities."""
        other = copy.copy(self)
        other.threshold = check_threshold(threshold)
        other.name = name
        other._scorer = self.scorer
        return other

    def reset(self, venv: VectorNavigation, idx: np.ndarray, tick: Tick) -> None:
        self.idx = idx

    def observe(self, tick: Tick) -> tuple[np.ndarray, np.ndarray]:
        """``(probability, ready)`` for the rows of ``idx``."""
        n = len(self.idx)
        return np.zeros(n), np.ones(n, dtype=bool)


class AlwaysOn(AlertSource):
    """The response on at every tick: the cost of responding without a monitor."""

    kind = "always"
    name = "response always on"

    def observe(self, tick):
        n = len(self.idx)
        return np.ones(n), np.ones(n, dtype=bool)


class OracleMonitor(AlertSource):
    """Privileged: alert exactly when the nominal controller would meet a failure of
    severity level ``min_level`` or worse (1: any failure, the monitors' training target;
    2: near-miss or collision; 3: collision) within ``horizon`` steps. No upper bound on
    the frontier: it knows the future of the nominal controller, not of the response."""

    kind = "oracle"
    sees_limit = True  # its rollout ends at the step limit

    def __init__(self, horizon: int = 50, min_level: int = 1) -> None:
        if min_level not in (1, 2, 3):
            raise ConfigError(f"oracle level: must be 1, 2 or 3, got {min_level!r}")
        self.horizon = int(horizon)
        self.min_level = int(min_level)
        what = {1: "any failure", 2: "near-miss or worse", 3: "collision"}[self.min_level]
        self.name = f"oracle ({what}, h={self.horizon}; privileged)"

    def reset(self, venv, idx, tick):
        super().reset(venv, idx, tick)
        self.mask = np.zeros(venv.n, dtype=bool)
        self.mask[idx] = True

    def observe(self, tick):
        ahead = tick.venv.lookahead(self.horizon, self.mask)[self.idx]
        return (ahead >= self.min_level).astype(np.float64), np.ones(len(self.idx), bool)


class LearnedMonitor(AlertSource):
    """A (scripted) navfail monitor (a network or a hand rule) at a frozen threshold."""

    kind = "learned"
    graded = True

    def __init__(self, monitor: torch.nn.Module, threshold: float, name: str,
                 kind: str = "learned") -> None:
        self.monitor = monitor
        self.threshold = check_threshold(threshold)
        self.window = int(monitor.window)  # the monitor's own window, never a default
        self.name = name
        self.kind = kind
        self.reads_commands = bool(getattr(monitor.extractor, "command", False))
        self.n_channels = int(monitor.n_channels)

    def reset(self, venv, idx, tick):
        super().reset(venv, idx, tick)
        self.key = None
        if self.monitor.use_raw:  # a raw-window monitor (1D-conv): one batched call a tick
            tick.register_raw(self.window)
        else:  # window features updated per tick for all rows, scored by its own network
            self.key = tick.register_features(extractor_settings(self.monitor))

    def observe(self, tick):
        n = len(self.idx)
        prob = np.zeros(n)
        x = tick.features(self.key) if self.key is not None else tick.raw(self.window)
        if x is not None and self.key is None:  # its channels (the commands come last)
            x = x[:, :, :self.n_channels]
        if x is None:
            return prob, np.zeros(n, dtype=bool)
        live = tick.active[self.idx]  # an ended episode is never scored again
        if not live.any():
            return prob, live
        heads, inverse = tick.venv.distinct(self.idx[live])  # one score per history
        batch = x if len(heads) == len(x) else x[heads]  # no copy if it serves every row
        with torch.no_grad():  # the monitor's own scoring core (fail-safe inside)
            t = torch.from_numpy(np.ascontiguousarray(batch))
            p = self.monitor.score_inputs(t) if self.key is not None else self.monitor(t)[0]
        prob[live] = p.numpy()[inverse]
        return prob, live


class TreeMonitor(AlertSource):
    """A tree ensemble (XGBoost, random forest) scored through its library's batched
    ``predict_proba`` on the window features, standardised with its fold's scaler. A
    probability that is not finite alerts (fail-safe)."""

    kind = "learned"
    graded = True

    def __init__(self, estimator: Any, feature_mean: np.ndarray, feature_std: np.ndarray,
                 settings: dict, threshold: float, name: str) -> None:
        self.estimator = estimator
        self.mean = np.asarray(feature_mean, np.float32)
        self.std = np.asarray(feature_std, np.float32)
        self.settings = dict(settings)
        self.window = int(settings["window"])
        self.threshold = check_threshold(threshold)
        self.name = name
        self.reads_commands = bool(settings.get("command", False))

    def reset(self, venv, idx, tick):
        super().reset(venv, idx, tick)
        self.key = tick.register_features(self.settings)

    def observe(self, tick):
        n = len(self.idx)
        prob = np.zeros(n)
        x = tick.features(self.key)
        live = tick.active[self.idx]
        if x is None or not live.any():
            return prob, live & (x is not None)
        heads, inverse = tick.venv.distinct(self.idx[live])  # one score per history
        prob[live] = self.probabilities(x[heads])[inverse]
        return prob, live

    def probabilities(self, features: np.ndarray) -> np.ndarray:
        """Fail-safe probabilities of window features ``(n, 21)``: the fold's scaler, the
        library's ``predict_proba``, 1.0 where it is not finite."""
        z = ((features - self.mean) / self.std).astype(np.float32)
        p = np.asarray(self.estimator.predict_proba(z)[:, 1], dtype=np.float64)
        return np.where(np.isfinite(p), p, 1.0)


@dataclass(frozen=True)
class Condition:
    """An alert source at a threshold (``None``: the source's own)."""

    source: AlertSource
    threshold: float | None = None

    @property
    def limit(self) -> float:
        return float(self.source.threshold if self.threshold is None else self.threshold)


@dataclass
class Outcome:
    """Per-episode results of one condition."""

    steps: np.ndarray  # states visited, start included (the simulator's timesteps)
    collided: np.ndarray
    reached: np.ndarray  # the goal without contact: a success
    near_miss_steps: np.ndarray
    slowed: np.ndarray  # ticks responding (slowed, stopped or on the fallback controller;
    # graded: the summed share of the full slow-down)
    goal: np.ndarray | None = None  # the goal, contact or not (None: as ``reached``)
    path_m: np.ndarray | None = None  # the distance driven (m, the true pose)

    def mission_time(self, dt: float, limit_steps: int) -> np.ndarray:
        """Seconds to the goal for a success; the time limit for any other episode (a
        time-out, or a contact: the mission was not done within the limit)."""
        return np.where(self.reached, (self.steps - 1) * dt, limit_steps * dt)

    @staticmethod
    def mean(outs: Sequence[Outcome]) -> Outcome:
        """The per-episode mean over conditions that drove the same episodes (a monitor
        recipe over its training seeds): rates become shares."""
        def m(name: str) -> np.ndarray:
            return np.mean([np.asarray(getattr(o, name), np.float64) for o in outs], axis=0)

        return Outcome(m("steps"), m("collided"), m("reached"), m("near_miss_steps"),
                       m("slowed"), m("goal_or_reached"),
                       m("path_m") if all(o.path_m is not None for o in outs) else None)

    @property
    def goal_or_reached(self) -> np.ndarray:
        return self.reached if self.goal is None else self.goal


@contextlib.contextmanager
def drive_threads(n: int) -> Iterator[None]:
    """The loop's compiled kernels (simulator, oracle, window features) and XGBoost's
    prediction on ``n`` threads, while torch (training, the networks' scoring) keeps its
    own count. Each episode's row is computed by one thread in every kernel and
    XGBoost predicts each row on one thread, so the outcomes do not depend on ``n``
    (``study/tests/test_closed_loop.py``); the forest's vote sum does, so it is left at its
    own ``n_jobs``."""
    import numba
    from threadpoolctl import threadpool_limits

    check_int("drive_threads", n, low=1)
    kept = numba.get_num_threads(), torch.get_num_threads()
    numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))
    try:
        with threadpool_limits(n, user_api="openmp"):  # XGBoost's OpenMP pool ...
            torch.set_num_threads(kept[1])  # ... and torch's, put back
            yield
    finally:
        numba.set_num_threads(kept[0])
        torch.set_num_threads(kept[1])


def run_lockstep(cfg: SimConfig, seed: int, n_episodes: int, source: AlertSource,
                 policy: Policy) -> Outcome:
    """Drive episodes ``0 .. n_episodes-1`` of dataset ``(cfg, seed)`` with one condition."""
    return run_conditions(cfg, seed, n_episodes, [Condition(source)], policy)[0]


def run_conditions(cfg: SimConfig, seed: int, n_episodes: int,
                   conditions: Sequence[Condition], policy: Policy,
                   on_tick: Callable[[Tick, np.ndarray], None] | None = None,
                   share_histories: bool = True, command_channels: bool | None = None
                   ) -> list[Outcome]:
    """Drive episodes ``0 .. n_episodes-1`` of dataset ``(cfg, seed)`` under every
    condition at once (each its own copy of the episodes; conditions that share a source
    share its batched call); one :class:`Outcome` per condition. ``on_tick(tick,
    running)`` sees every tick after the decision and before the step, with
    ``tick.prob``, ``tick.ready`` and ``tick.responding`` set (on-policy data, example
    episodes). The copies of an episode share their history until their commands first
    differ, and each distinct history is simulated and scored once
    (:class:`~study.closed_loop.vector_env.VectorNavigation`); ``share_histories=False``
    simulates every row, for the same outcomes. The rows carry the command channels
    where a source reads them (or ``command_channels`` says so)."""
    return _drive(cfg, seed, n_episodes, conditions, policy, on_tick, share_histories,
                  command_channels=command_channels)[0]


def run_conditions_at(cfg: SimConfig, seed: int, n_episodes: int,
                      conditions: Sequence[Condition], policy: Policy,
                      limits: Sequence[int]) -> dict[int, list[Outcome]]:
    """:func:`run_conditions` at each step limit of ``limits`` (``cfg``'s own is not
    used), from one drive to the longest. A drive that stops at limit L is the first L
    steps of a longer one (the same episodes, states and decisions), so the shorter
    limits' outcomes are read off the long drive as it passes them; only sources whose
    probabilities depend on the limit (``sees_limit``: the oracle, whose look-ahead
    stops there) are driven again at each shorter limit. Equal to one
    :func:`run_conditions` per limit (``study/tests/test_closed_loop.py``)."""
    wanted = sorted({check_int("limits", x, low=1) for x in limits})
    if not wanted:
        raise ConfigError("limits: at least one step limit needed")

    def at(limit: int) -> SimConfig:
        return replace(cfg, world=replace(cfg.world, max_steps=limit))

    last, earlier = _drive(at(wanted[-1]), seed, n_episodes, conditions, policy,
                           snapshot_at=tuple(wanted[:-1]))
    out = {wanted[-1]: last, **earlier}
    again = [j for j, c in enumerate(conditions) if c.source.scorer.sees_limit]
    for limit in wanted[:-1] if again else ():
        redo = run_conditions(at(limit), seed, n_episodes, [conditions[j] for j in again],
                              policy)
        for j, o in zip(again, redo, strict=True):
            out[limit][j] = o
    return out


def _drive(cfg: SimConfig, seed: int, n_episodes: int, conditions: Sequence[Condition],
           policy: Policy, on_tick: Callable[[Tick, np.ndarray], None] | None = None,
           share_histories: bool = True, snapshot_at: tuple[int, ...] = (),
           command_channels: bool | None = None
           ) -> tuple[list[Outcome], dict[int, list[Outcome]]]:
    """:func:`run_conditions`, and the outcomes as a drive with each shorter step limit
    of ``snapshot_at`` would have ended them."""
    if not conditions:
        return [], {limit: [] for limit in snapshot_at}
    if policy.mode == "graded" and not all(c.source.graded for c in conditions):
        raise ConfigError("policy.mode: graded needs a monitor's probability")
    k = len(conditions)
    if command_channels is None:
        command_channels = any(c.source.scorer.reads_commands for c in conditions)
    venv = VectorNavigation(cfg, seed, np.tile(np.arange(n_episodes), k),
                            share_histories=share_histories,
                            command_channels=command_channels)
    n = venv.n
    g_fallback = (replace(cfg, controller=SimConfig().controller).global_vector()
                  if policy.mode == "fallback" else None)
    rows, cmd = venv.reset()
    tick = Tick(venv)
    thr = np.repeat([check_threshold(c.limit) for c in conditions], n_episodes)
    served: dict[int, tuple[AlertSource, list[int]]] = {}
    for j, c in enumerate(conditions):
        sc = c.source.scorer
        served.setdefault(id(sc), (sc, []))[1].append(j)
    groups = []
    for source, js in served.values():
        idx = np.concatenate([np.arange(j * n_episodes, (j + 1) * n_episodes) for j in js])
        source.reset(venv, idx, tick)
        groups.append((source, idx))
    steps = np.ones(n, dtype=np.int64)
    near = np.zeros(n, dtype=np.int64)
    slowed = np.zeros(n)
    collided = np.zeros(n, dtype=bool)
    path = np.zeros(n)
    alert = np.zeros(n, dtype=bool)
    up = np.zeros(n, dtype=np.int64)
    down = np.zeros(n, dtype=np.int64)
    prob = np.zeros(n)
    ready = np.zeros(n, dtype=bool)
    s = policy.speed_scale
    term_contact = bool(cfg.terminate_on_contact)

    def outcomes() -> list[Outcome]:
        """Each condition's outcome if the drive ended now (copies)."""
        reached = venv.terminated & ~collided
        goal = venv.terminated & ~(collided & term_contact)
        return [Outcome(*(a[j * n_episodes:(j + 1) * n_episodes].copy()
                          for a in (steps, collided, reached, near, slowed, goal, path)))
                for j in range(k)]

    taken: dict[int, list[Outcome]] = {}
    it = 0
    while venv.active.any():
        act = venv.active.copy()
        tick.advance(rows, act)
        for source, idx in groups:
            prob[idx], ready[idx] = source.observe(tick)
        ready &= act
        factor = np.ones(n)
        if policy.mode == "graded":
            g = np.where(ready, 1.0 - (1.0 - s) * np.minimum(prob / np.maximum(thr, 1e-9),
                                                               1.0), 1.0)
            factor = g
            slowed[act] += (1.0 - g[act]) / max(1.0 - s, 1e-9)
        else:
            above = ready & (prob >= thr)
            up = np.where(above, up + 1, 0)
            down = np.where(above, 0, down + 1)
            alert = np.where(up >= policy.on_ticks, True,
                             np.where(down >= policy.off_ticks, False, alert)) & ready
            on = alert & act
            if g_fallback is not None:
                cmd = np.where(on[:, None], venv.commands_of(g_fallback, on), cmd)
            else:
                factor[on] = s if policy.mode == "scale" else 0.0
            slowed[on] += 1
        if on_tick is not None:  # the state before the step, and this tick's decision
            tick.prob, tick.ready = prob, ready
            tick.responding = factor < 1.0 if g_fallback is None else on
            # the alert itself (a response of speed x1 responds to nothing: a shadow)
            tick.alerting = tick.responding if policy.mode == "graded" else alert & act
            on_tick(tick, act)
        before = venv.state[:, :2].copy()
        sev, _ = venv.step(cmd[:, 0] * factor, cmd[:, 1])
        path[act] += np.hypot(*(venv.state[act, :2] - before[act]).T)
        steps[act] += 1
        near += sev == labels.NEAR_MISS
        collided |= sev == labels.COLLISION
        rows, cmd = venv.rows(), venv.commands()
        # a drive with limit L ends every running episode after this step at tick L - 2
        for limit in [x for x in snapshot_at if max(x - 2, 0) == it and x not in taken]:
            taken[limit] = outcomes()
        it += 1
    final = outcomes()
    return final, {limit: taken.get(limit, final) for limit in snapshot_at}


def summarize(out: Outcome, dt: float, n_boot: int = 1000, seed: int = 0,
              limit_steps: int | None = None, baseline: Outcome | None = None) -> dict:
    """Counts, rates and 95 % bootstrap intervals over episodes: contacts, goal rate,
    success rate (the goal without contact); with ``limit_steps`` and a ``baseline`` (no
    monitor, the same episodes) the extra mission time per episode (p50, p90: a failed
    episode counts at the limit). The same resampled episodes serve every statistic."""
    n = len(out.steps)
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0, 7)))
    pick = rng.integers(0, n, size=(n_boot, n))
    reached = np.asarray(out.reached, np.float64)
    goal = np.asarray(out.goal_or_reached, np.float64)
    collided = np.asarray(out.collided, np.float64)

    def ci(x: np.ndarray) -> list[float]:
        return [float(np.percentile(x, 2.5)), float(np.percentile(x, 97.5))]

    moves = max(float((np.asarray(out.steps) - 1).sum()), 1.0)
    ok = reached > 0
    res = {
        "episodes": n,
        "episodes_in_contact": float(collided.sum()),
        "episodes_in_contact_ci95": ci(collided[pick].sum(axis=1)),
        "goal_rate": float(goal.mean()),
        "goal_rate_ci95": ci(goal[pick].mean(axis=1)),
        "success_rate": float(reached.mean()),
        "success_rate_ci95": ci(reached[pick].mean(axis=1)),
        "mean_time_to_goal_s": float(np.average((np.asarray(out.steps) - 1)[ok] * dt,
                                                weights=reached[ok])) if ok.any()
        else float("nan"),
        "slowed_fraction": float(np.asarray(out.slowed).sum() / moves),
        "near_miss_steps": float(np.asarray(out.near_miss_steps).sum()),
        "timesteps": float(np.asarray(out.steps).sum()),
    }
    if limit_steps is not None and baseline is not None:
        extra = out.mission_time(dt, limit_steps) - baseline.mission_time(dt, limit_steps)
        for q in (50, 90):
            res[f"extra_time_p{q}_s"] = float(np.percentile(extra, q))
            res[f"extra_time_p{q}_s_ci95"] = ci(np.percentile(extra[pick], q, axis=1))
    return res


def paired_difference(a: np.ndarray, b: np.ndarray, n_boot: int = 2000, seed: int = 0
                      ) -> dict[str, float]:
    """``sum(a) - sum(b)`` over the same episodes with its paired 95 % bootstrap interval
    (episodes resampled together), e.g. contact episodes of two conditions."""
    d = np.asarray(a, np.float64) - np.asarray(b, np.float64)
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0, 11)))
    sums = d[rng.integers(0, len(d), size=(n_boot, len(d)))].sum(axis=1)
    return {"diff": float(d.sum()), "lo": float(np.percentile(sums, 2.5)),
            "hi": float(np.percentile(sums, 97.5))}


def pareto(records: list[dict]) -> list[bool]:
    """Which records no other record beats on both contacts (fewer) and success rate
    (higher; the goal rate for records without one)."""
    pts = [(r["episodes_in_contact"], r.get("success_rate", r.get("goal_rate")))
           for r in records]
    out = []
    for c, g in pts:
        dominated = any((c2 <= c and g2 >= g) and (c2 < c or g2 > g) for c2, g2 in pts)
        out.append(not dominated)
    return out
