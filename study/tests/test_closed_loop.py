"""The lockstep closed loop: same trajectories as step by step, many conditions at once,
policies, rules, trees, the oracle, the summaries and the verdict's rules."""

import math

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from navfail.checks import ConfigError
from navfail.sim import SimConfig
from navfail.sim.env import NavigationEnv
from study.closed_loop.lockstep import (
    AlertSource,
    AlwaysOn,
    Condition,
    LearnedMonitor,
    OracleMonitor,
    Outcome,
    Policy,
    pareto,
    run_conditions,
    run_lockstep,
    summarize,
)
from study.closed_loop.verdict import closed_loop_verdict
from tests.conftest import ROOT, config_dir
from tests.oracles.closed_loop_step import run_episode

N = 8


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    """The collision-inclusive config, its simulator config and a small training table."""
    from navfail.data.load import load_table

    with initialize_config_dir(str(config_dir("closed_loop")), version_base="1.3"):
        c = compose("closed_loop", overrides=["data.n_episodes=60",
                                              "data.windows.n_normal=1500",
                                              "models.lr.max_epochs=5"])
    d = OmegaConf.to_container(c.data, resolve=True)
    return c, SimConfig.from_dict(d), load_table(d, 0, tmp_path_factory.mktemp("cache"))


@pytest.fixture(scope="module")
def setup(data):
    """The simulator config and a small LR monitor trained on it."""
    from study.closed_loop import train_monitor

    c, cfg, table = data
    trained = train_monitor(table, OmegaConf.to_container(c.models.lr), "fixed", {}, 0, 0.5)
    return cfg, trained.make(0.5, "lr").monitor


class _BatchedCall(LearnedMonitor):
    """The raw-window path (one batched TorchScript call a tick) for a feature monitor."""

    def reset(self, venv, idx, tick):
        super().reset(venv, idx, tick)
        self.key = None
        tick.register_raw(self.window)


class _Shadow(LearnedMonitor):
    """Drives the loop with ``lead`` and scores the same rows with ``other`` on the side:
    ``gap`` is the largest difference of their probabilities on the windows both scored."""

    def __init__(self, lead: LearnedMonitor, other: LearnedMonitor) -> None:
        super().__init__(lead.monitor, lead.threshold, lead.name)
        self.lead, self.other, self.gap, self.scored = lead, other, 0.0, 0

    def reset(self, venv, idx, tick):
        self.lead.reset(venv, idx, tick)
        self.other.reset(venv, idx, tick)

    def observe(self, tick):
        p, ready = self.lead.observe(tick)
        q, ready_other = self.other.observe(tick)
        assert (ready == ready_other).all()
        self.gap = max(self.gap, float(np.abs(p - q)[ready].max(initial=0.0)))
        self.scored += int(ready.sum())
        return p, ready


def test_incremental_and_batched_scoring_drive_the_same_episodes(setup):
    cfg, monitor = setup
    a = run_lockstep(cfg, 1, N, LearnedMonitor(monitor, 0.99, "lr"), Policy("scale", 0.3))
    b = run_lockstep(cfg, 1, N, _BatchedCall(monitor, 0.99, "lr"), Policy("scale", 0.3))
    for field in ("steps", "collided", "reached", "near_miss_steps", "slowed"):
        assert getattr(a, field).tolist() == getattr(b, field).tolist()
    assert 0 < a.slowed.sum() < (a.steps - 1).sum()
    # graded: the speed follows the probability, so the two paths' float32 rounding feeds
    # back into the trajectory, and over 500 ticks the loop amplifies it chaotically (the
    # summed slow-down of two such runs differed by 6e-7 to 2e-2 relative over 10 seeds
    # and two thread counts). What must hold is that both paths give the same probability
    # on the same states: the batched path scores the incremental one's trajectory.
    shadow = _Shadow(LearnedMonitor(monitor, 0.9, "lr"), _BatchedCall(monitor, 0.9, "lr"))
    a = run_lockstep(cfg, 1, N, shadow, Policy("graded", 0.3))
    assert shadow.scored > 1000 and shadow.gap < 1e-5
    assert 0 < a.slowed.sum()


def _reference(cfg, monitor, mode="scale", speed=0.3, threshold=0.5):
    names, confs = cfg.configuration_names, cfg.assign_configurations(1)
    env = NavigationEnv(cfg, configuration=names[0], seed=1)
    if monitor is not None:
        monitor.threshold = threshold  # the scripted monitor's push reads its threshold
    return [run_episode(env, k, names[confs[k]], monitor, mode, speed) for k in range(N)]


@pytest.mark.parametrize("mode", ["scale", "stop_rotate"])
def test_lockstep_reproduces_the_step_by_step_loop(setup, mode):
    cfg, monitor = setup
    # threshold 0.99: some episodes slowed, some reaching the goal (0.5 slows all of them)
    for source, mon in ((AlertSource(), None), (LearnedMonitor(monitor, 0.99, "lr"), monitor)):
        out = run_lockstep(cfg, 1, N, source, Policy(mode, 0.3))
        ref = _reference(cfg, mon, mode, threshold=getattr(source, "threshold", 0.5))
        assert out.steps.tolist() == [r.steps for r in ref]
        assert out.collided.tolist() == [r.collided for r in ref]
        assert out.reached.tolist() == [r.reached_goal for r in ref]
        assert out.near_miss_steps.tolist() == [r.near_miss_steps for r in ref]
        assert out.slowed.astype(int).tolist() == [r.slowed_steps for r in ref]
        assert out.reached.any()  # the comparison sees episodes of different lengths
        if mon is not None:
            assert 0 < out.slowed.sum() < (out.steps - 1).sum()


def test_policies_rules_and_oracle_change_the_loop(setup):
    cfg, monitor = setup
    base = run_lockstep(cfg, 1, N, AlertSource(), Policy())
    assert base.slowed.sum() == 0
    slow = run_lockstep(cfg, 1, N, AlwaysOn(), Policy("scale", 0.5))
    assert (slow.slowed == slow.steps - 1).all()
    assert slow.steps.sum() > base.steps.sum()  # half speed: longer episodes
    stop = run_lockstep(cfg, 1, N, AlwaysOn(), Policy("stop_rotate"))
    assert not stop.reached.any()  # never moves forward
    deb = run_lockstep(cfg, 1, N, LearnedMonitor(monitor, 0.5, "lr"), Policy("scale", 0.3, 3, 5))
    plain = run_lockstep(cfg, 1, N, LearnedMonitor(monitor, 0.5, "lr"), Policy("scale", 0.3))
    assert deb.slowed.sum() != plain.slowed.sum()
    graded = run_lockstep(cfg, 1, N, LearnedMonitor(monitor, 0.5, "lr"), Policy("graded", 0.3))
    assert 0 < graded.slowed.sum() and not np.allclose(graded.slowed, np.round(graded.slowed))
    oracle = run_lockstep(cfg, 1, N, OracleMonitor(50), Policy())
    high = run_lockstep(cfg, 1, N, OracleMonitor(50, min_level=2), Policy())
    assert oracle.slowed.sum() > high.slowed.sum() > 0  # near-misses are a subset of failures
    collision = run_lockstep(cfg, 1, N, OracleMonitor(50, min_level=3), Policy())
    assert high.slowed.sum() >= collision.slowed.sum()
    with pytest.raises(ValueError, match="graded needs a monitor's probability"):
        run_lockstep(cfg, 1, N, AlwaysOn(), Policy("graded"))


class _FreshOracle(OracleMonitor):
    """The oracle with every rollout simulated afresh at every tick."""

    def observe(self, tick):
        tick.venv.forget_lookahead()
        return super().observe(tick)


def test_kept_rollouts_give_the_oracle_the_same_answers(setup):
    cfg, _ = setup
    for policy in (Policy("scale", 0.3), Policy("fallback")):
        kept = run_conditions(cfg, 1, N, [Condition(OracleMonitor(50, 2)),
                                          Condition(OracleMonitor(50, 3))], policy)
        fresh = run_conditions(cfg, 1, N, [Condition(_FreshOracle(50, 2)),
                                           Condition(_FreshOracle(50, 3))], policy)
        for a, b in zip(kept, fresh, strict=True):
            for f in ("steps", "collided", "reached", "slowed"):
                np.testing.assert_array_equal(getattr(a, f), getattr(b, f))


def test_kept_rollouts_survive_detours_strides_and_a_new_horizon(setup):
    from study.closed_loop.vector_env import VectorNavigation

    cfg, _ = setup
    rng = np.random.default_rng(0)
    venv, fresh = VectorNavigation(cfg, 1, np.arange(N)), VectorNavigation(cfg, 1, np.arange(N))
    (_, cmd), _ = venv.reset(), fresh.reset()
    asked = 0
    for tick in range(400):
        if tick % 3 == 0 or tick > 300:  # every 3rd tick, then every tick
            h = 50 if tick < 350 else 20
            mask = rng.random(N) < 0.8
            fresh.forget_lookahead()
            np.testing.assert_array_equal(venv.lookahead(h, mask), fresh.lookahead(h, mask))
            asked += 1
        slow = np.where(rng.random(N) < 0.1, 0.5, 1.0)  # a detour now and then
        v, w = cmd[:, 0] * slow, cmd[:, 1]
        venv.step(v, w)
        fresh.step(v, w)
        if not venv.active.any():
            break
        cmd = venv.commands()
    assert asked > 100


def test_policy_validation():
    with pytest.raises(ValueError, match=r"policy\.mode: unknown 'brake'"):
        Policy("brake")
    with pytest.raises(ValueError, match=r"policy\.on_ticks"):
        Policy(on_ticks=0)


def test_summary_counts_a_failed_episode_at_the_limit():
    rng = np.random.default_rng(0)
    n = 50
    steps = rng.integers(100, 500, n)
    collided = rng.random(n) < 0.2
    reached = ~collided & (rng.random(n) < 0.8)
    out = Outcome(steps, collided, reached, np.zeros(n), np.zeros(n), reached.copy())
    base = Outcome(steps - 10, collided, reached, np.zeros(n), np.zeros(n), reached.copy())
    s = summarize(out, 0.1, n_boot=500, limit_steps=1000, baseline=base)
    lo, hi = s["episodes_in_contact_ci95"]
    assert lo <= s["episodes_in_contact"] <= hi
    assert s["success_rate_ci95"][0] <= s["success_rate"] <= s["success_rate_ci95"][1]
    assert s["success_rate"] == pytest.approx(reached.mean())
    assert s["extra_time_p50_s"] == pytest.approx(1.0)  # 10 more ticks; failures at the limit
    t = out.mission_time(0.1, 1000)
    assert (t[~reached] == 100.0).all() and np.allclose(t[reached], (steps[reached] - 1) / 10)
    mean = Outcome.mean([out, Outcome(steps, ~collided, ~reached, np.zeros(n), np.zeros(n))])
    assert np.allclose(mean.collided, 0.5) and np.allclose(mean.reached, 0.5)


def test_pareto_and_the_verdict_choose_on_half_and_judge_on_the_other():
    def rec(i, name, kind, w=None, policy="scale x0.3"):
        return {"id": i, "name": name, "kind": kind, "weighting": w, "policy": policy,
                "maps": "held-out", "max_steps": 1000, "episodes_in_contact": 0,
                "success_rate": 0.0}

    n = 200
    rng = np.random.default_rng(1)
    episodes = {}

    def add(i, contact_p, success_p):
        c = rng.random(n) < contact_p
        episodes[f"{i}/contact"] = c.astype(float)
        episodes[f"{i}/success"] = ((~c) & (rng.random(n) < success_p)).astype(float)

    recs = [rec(0, "no monitor", "none"), rec(1, "rule d=0.8", "rule"),
            rec(2, "xgb fixed FPR 0.05", "learned", "fixed"),
            rec(3, "lr class_balanced FPR 0.05", "learned", "class_balanced"),
            rec(4, "oracle", "oracle")]
    add(0, 0.30, 1.0)
    add(1, 0.20, 1.0)
    add(2, 0.02, 1.0)   # far fewer contacts at the same success
    add(3, 0.19, 1.0)
    add(4, 0.0, 1.0)
    from types import SimpleNamespace

    s = SimpleNamespace(success_floors=(0.5, 0.99), n_boot=500, eval_seed=1, max_steps=1000)
    v = closed_loop_verdict(recs, episodes, s)
    f0, f1 = v["groups"][0]["floors"]
    assert f0["best"]["learned"].startswith("xgb fixed") and f0["best"]["rules"].startswith(
        "rule")  # the oracle is never a competitor
    assert f0["q1"]["winner"] == "first" and f0["q1"]["hi"] < 0
    assert f0["q2"]["winner"] == "first"  # cost-sensitive (xgb fixed) beats class-balanced
    assert f1["q1"] is None  # no condition keeps a 0.99 success rate
    assert v["status"] == "holds" and v["learned_wins"] == 1
    assert "rules fixed before the run" in v["text"]
    for r in recs:
        r["episodes_in_contact"] = episodes[f"{r['id']}/contact"].sum()
        r["success_rate"] = episodes[f"{r['id']}/success"].mean()
    assert pareto(recs[:4])[2] is True and pareto(recs[:4])[0] is False


def test_many_conditions_at_once_drive_each_as_alone(setup):
    """One lockstep run of several conditions (operating points sharing one scorer, the
    oracle, the response always on) gives each condition the episodes it has alone."""
    cfg, monitor = setup
    calls = []

    class Counted(LearnedMonitor):
        def observe(self, tick):
            calls.append(tick.count)
            return super().observe(tick)

    base = Counted(monitor, 0.99, "lr")
    conds = [Condition(base), Condition(base.at(0.9, "lr 0.9")), Condition(AlwaysOn()),
             Condition(OracleMonitor(50, 3)), Condition(base.at(0.5, "lr 0.5"))]
    together = run_conditions(cfg, 1, N, conds, Policy("scale", 0.3))
    assert len(calls) == len(set(calls))  # one batched call per tick for the three points
    for c, got in zip(conds, together, strict=True):
        alone = run_lockstep(cfg, 1, N, c.source, Policy("scale", 0.3))
        for field in ("steps", "collided", "reached", "near_miss_steps", "slowed"):
            assert getattr(got, field).tolist() == getattr(alone, field).tolist(), field
    assert together[0].slowed.sum() < together[1].slowed.sum() < together[4].slowed.sum()


@pytest.mark.parametrize("mode", ["scale", "fallback"])
def test_shorter_limits_read_off_one_long_drive_equal_their_own_drives(setup, mode):
    """A drive's outcomes at a shorter step limit, read off the longer drive as it passes
    it (the oracle, whose look-ahead stops at the limit, driven again), are those of a
    drive with that limit: the paper's 500-step sensitivity row costs no second drive."""
    from dataclasses import replace

    from study.closed_loop.lockstep import run_conditions_at

    cfg, monitor = setup
    lr = LearnedMonitor(monitor, 0.5, "lr")
    conds = [Condition(AlertSource()), Condition(AlwaysOn()), Condition(lr),
             Condition(lr.at(0.9, "lr 0.9")), Condition(OracleMonitor(50, 2)),
             Condition(OracleMonitor(50, 3))]
    limits = (1, 2, 60, 150, 400)
    got = run_conditions_at(cfg, 1, N, conds, Policy(mode, 0.3), limits)
    assert sorted(got) == list(limits)
    for limit in limits:
        alone = run_conditions(replace(cfg, world=replace(cfg.world, max_steps=limit)), 1, N,
                               conds, Policy(mode, 0.3))
        for c, a, b in zip(conds, got[limit], alone, strict=True):
            for f in ("steps", "collided", "reached", "near_miss_steps", "slowed", "goal"):
                assert getattr(a, f).tolist() == getattr(b, f).tolist(), (limit, c.source.name,
                                                                          f)
    assert got[150][0].reached.sum() < got[400][0].reached.sum()  # the limit bites
    with pytest.raises(ConfigError, match="limits"):
        run_conditions_at(cfg, 1, N, conds, Policy(mode, 0.3), [0])


def test_counterfactual_rates_split_the_time_on_by_what_each_state_needed(setup):
    """Each running tick labelled by the nominal controller's future: the oracle of the
    same target responds on exactly the positive ticks, the response always on on all,
    no monitor on none; the outcomes are the drive's own."""
    from study.closed_loop.anatomy import counterfactual_rates

    cfg, monitor = setup
    conds = [Condition(AlertSource()), Condition(AlwaysOn()), Condition(OracleMonitor(50, 1)),
             Condition(LearnedMonitor(monitor, 0.5, "lr"))]
    outs, rates = counterfactual_rates(cfg, 1, N, conds, Policy("scale", 0.3), 50)
    alone = run_conditions(cfg, 1, N, conds, Policy("scale", 0.3))
    for a, b in zip(outs, alone, strict=True):
        assert a.steps.tolist() == b.steps.tolist() and a.slowed.tolist() == b.slowed.tolist()
    none, always, oracle, lr = rates
    assert none["in_loop_fpr"] == none["in_loop_tpr"] == 0.0 < none["positive_share"]
    assert always["in_loop_fpr"] == always["in_loop_tpr"] == 1.0
    assert oracle["in_loop_fpr"] == 0.0 and oracle["in_loop_tpr"] == 1.0
    for r, o in zip(rates, outs, strict=True):  # every running tick is counted once
        assert r["ticks"] == float((o.steps - 1).sum())
    assert 0.0 < lr["in_loop_tpr"] <= 1.0


def test_fallback_always_on_is_the_primary_controller(setup):
    """An alert that never goes off hands every tick to the fallback controller: the
    episodes are then exactly those of the same scenario simulated with the primary
    study's controller; an alert that never comes on changes nothing."""
    from dataclasses import replace

    from navfail.sim import slots as L
    from study.closed_loop.vector_env import VectorNavigation

    cfg, _ = setup
    fb = run_lockstep(cfg, 1, N, AlwaysOn(), Policy("fallback"))
    primary = replace(cfg, controller=SimConfig().controller)
    ref = run_lockstep(primary, 1, N, AlertSource(), Policy())
    # the fallback runs at nominal gains: compare the episodes whose scenario has them
    p = VectorNavigation(cfg, 1, np.arange(N)).params
    nominal = (p[:, L.P_REP_SCALE] == 1.0) & (p[:, L.P_SPEED_SCALE] == 1.0)
    assert 0 < nominal.sum() < N
    for field in ("steps", "collided", "near_miss_steps"):
        assert getattr(fb, field)[nominal].tolist() == getattr(ref, field)[nominal].tolist()
    assert (fb.slowed == fb.steps - 1).all()
    never = run_lockstep(cfg, 1, N, AlertSource(), Policy("fallback"))
    base = run_lockstep(cfg, 1, N, AlertSource(), Policy())
    assert never.steps.tolist() == base.steps.tolist() and never.slowed.sum() == 0
    assert fb.steps.tolist() != base.steps.tolist()  # the fallback does change the path


def test_closed_loop_settings_are_declared_on_their_fields():
    """Each closed-loop setting's rule is on its field: a bad entry of any list is
    refused by the setting's name before any work."""
    from omegaconf import OmegaConf

    from navfail.checks import ConfigError
    from study.closed_loop import check_config
    from study.closed_loop.experiment import ClosedLoopSettings

    base = OmegaConf.load(config_dir("closed_loop") / "closed_loop.yaml")
    keys = {f for f in ClosedLoopSettings.__dataclass_fields__}
    assert keys <= set(base), keys - set(base)  # every declared setting is in the config
    from navfail.cli import data_config

    for key, bad, message in (("oracle_levels", [1, 4], "oracle_levels: must be an integer in "
                               "[1, 3], got 4"),
                              ("rule_distances", [0.5, 0], "rule_distances: must be a finite "
                               "number > 0, got 0"),
                              ("policies", ["scale", "hover"], "policies: unknown 'hover'"),
                              ("debounce", [[1, 0]], "debounce: must be an integer >= 1"),
                              ("speed_scale", 1.5, "speed_scale: must be a finite number in"),
                              ("rules", ["lr"], "rules: 'lr' is not a hand rule"),
                              ("monitors", ["nope"], "monitors: unknown model 'nope'"),
                              ("eval_seed", 0, "eval_seed: must differ from every training"),
                              ("heldout_layout_seed", 0, "heldout_layout_seed: must differ")):
        cfg = OmegaConf.merge(base, {"data": data_config("sim_collision", ROOT / "configs"),
                                     "models": {"lr": {"_target_":
                                                       "navfail.models.LightningEstimator",
                                                       "arch": "lr"}},
                                     "monitors": ["lr"], "rules": [], "train_seeds": [0],
                                     key: bad})
        with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]")):
            check_config(cfg)


@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_a_tree_monitor_in_lockstep_drives_as_step_by_step(data):
    """XGBoost scored through its library per tick for every episode drives the episodes
    its one-call-per-step reference drives."""
    from study.closed_loop import train_monitor
    from tests.oracles.closed_loop_step import TreeStepMonitor

    _, cfg, table = data
    xgb = {"_target_": "navfail.models.XGBoostEstimator", "n_estimators": 10, "max_depth": 4,
           "n_jobs": 1}
    src = train_monitor(table, xgb, "fixed", {}, 0, 0.5, model="xgb").make(0.6, "xgb")
    out = run_lockstep(cfg, 1, N, src, Policy("scale", 0.3))
    names, confs = cfg.configuration_names, cfg.assign_configurations(1)
    env = NavigationEnv(cfg, configuration=names[0], seed=1)
    ref = [run_episode(env, k, names[confs[k]], TreeStepMonitor(src), "scale", 0.3)
           for k in range(N)]
    assert out.steps.tolist() == [r.steps for r in ref]
    assert out.slowed.astype(int).tolist() == [r.slowed_steps for r in ref]
    assert 0 < out.slowed.sum() < (out.steps - 1).sum()



def test_what_a_condition_responds_to(setup):
    """The oracle responds exactly where a failure of its level lies ahead of the nominal
    controller, so none of its responses is needless at that level; the response always
    on has needless ones, and every share is a share."""
    from study.closed_loop.anatomy import responding_states

    cfg, _ = setup
    got = responding_states(cfg, 1, N, [OracleMonitor(50, 2), OracleMonitor(50, 3),
                                        AlwaysOn(), AlertSource()], Policy("fallback"), 50)
    *got, never = got
    near, collision, always = got
    # no monitor responds at no tick: its shares are undefined, not 0
    assert never["responding_ticks"] == 0
    assert all(math.isnan(never[k]) for k in ("no_near_miss_ahead", "no_collision_ahead",
                                              "clearance_opening", "median_clearance_m"))
    assert near["responding_ticks"] > 0 and near["no_near_miss_ahead"] == 0.0
    assert collision["no_collision_ahead"] == 0.0
    assert always["no_near_miss_ahead"] > 0.5
    assert always["responding_ticks"] > near["responding_ticks"]
    for r in got:
        for k in ("no_near_miss_ahead", "no_collision_ahead", "clearance_opening"):
            assert 0.0 <= r[k] <= 1.0
        assert r["no_collision_ahead"] >= r["no_near_miss_ahead"]
        assert r["median_clearance_m"] > 0


@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_outcomes_do_not_depend_on_the_driving_threads(setup, data):
    """One thread or two for the kernels and XGBoost's prediction: the same episodes."""
    from study.closed_loop import train_monitor
    from study.closed_loop.lockstep import drive_threads

    cfg, monitor = setup
    _, _, table = data
    xgb = {"_target_": "navfail.models.XGBoostEstimator", "n_estimators": 30, "max_depth": 4,
           "n_jobs": -1}
    trees = train_monitor(table, xgb, "fixed", {}, 0, 0.5, model="xgb")
    conds = [Condition(OracleMonitor(50, 2)), Condition(LearnedMonitor(monitor, 0.5, "lr"))]
    conds += [Condition(trees.make(t, f"xgb {t}")) for t in (0.3, 0.5, 0.7, 0.9)]
    runs = []
    for n in (1, 2):
        with drive_threads(n):
            runs.append(run_conditions(cfg, 1, 40, conds, Policy("fallback")))
    for a, b in zip(*runs, strict=True):
        for f in ("steps", "collided", "reached", "slowed"):
            np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    assert sum(o.slowed.sum() for o in runs[0][2:]) > 0  # the trees did respond


@pytest.mark.parametrize("mode", ["scale", pytest.param("fallback", marks=pytest.mark.slow)])
def test_shared_histories_give_the_same_bytes_as_simulating_every_row(setup, data, mode):
    """Copies of an episode are simulated and scored once until their commands differ:
    every tick's states and decisions, and the outcomes, are the bytes of simulating and
    scoring every row, while far fewer rows are simulated. The probabilities agree to a
    float32 rounding (a network's batched call rounds by its batch's size, as it does
    when episodes end and leave its batch)."""
    from study.closed_loop import train_monitor

    cfg, monitor = setup
    _, _, table = data
    xgb = {"_target_": "navfail.models.XGBoostEstimator", "n_estimators": 20, "max_depth": 3,
           "n_jobs": 1}
    trees = train_monitor(table, xgb, "class_balanced", {}, 0, 0.5, model="xgb")
    lr = LearnedMonitor(monitor, 0.9, "lr")
    conds = [Condition(AlertSource()), Condition(AlwaysOn()), Condition(OracleMonitor(50, 3)),
             Condition(OracleMonitor(50, 2)), Condition(lr), Condition(lr.at(0.5, "lr .5"))]
    conds += [Condition(trees.make(t, f"xgb {t}")) for t in (0.5, 0.9)]

    def run(share):
        seen, heads, probs = [], [], []

        def on_tick(tick, running):
            v = tick.venv
            seen.append((v.state.tobytes(), v.readings.tobytes(), tick.responding.tobytes(),
                         running.tobytes()))
            probs.append(tick.prob.copy())
            heads.append(int((v.lineage[running] == np.flatnonzero(running)).sum()))
        outs = run_conditions(cfg, 1, 30, conds, Policy(mode), on_tick=on_tick,
                              share_histories=share)
        return outs, seen, heads, probs

    (a, seen_a, heads_a, p_a), (b, seen_b, heads_b, p_b) = run(True), run(False)
    assert len(seen_a) == len(seen_b) and seen_a == seen_b
    np.testing.assert_allclose(np.concatenate(p_a), np.concatenate(p_b), rtol=0, atol=1e-6)
    for x, y in zip(a, b, strict=True):
        for f in ("steps", "collided", "reached", "near_miss_steps", "slowed", "goal"):
            np.testing.assert_array_equal(getattr(x, f), getattr(y, f))
    assert sum(heads_a) < 0.8 * sum(heads_b)  # sharing did happen
    assert all(o.slowed.sum() > 0 for o in a[1:])  # every source responded somewhere


def test_on_policy_windows_are_labelled_by_the_nominal_controller_and_join_the_table(
        setup, data):
    """A collection round records each running episode's window every ``stride`` ticks,
    labels it with the nominal controller's worst severity within the horizon (the
    oracle's machinery), and adds it to the training table as new episodes."""
    from study.closed_loop.adapt import add_windows, collect

    cfg, monitor = setup
    _, _, table = data
    src = LearnedMonitor(monitor, 0.5, "lr")
    got = collect(cfg, 0, 4, src, Policy("fallback"), horizon=50, stride=5, window=10)
    ws = got.windows
    assert ws.raw.shape[1:] == (10, table.raw.shape[2]) and len(ws) > 20
    assert set(np.unique(ws.severity)) <= {0, 1, 2, 3}
    assert np.array_equal(ws.target, (ws.severity > 0).astype(np.int8))
    assert 0 < got.responding <= 1
    grown = add_windows(table, ws)
    assert len(grown) == len(table) + len(ws)
    assert set(grown.group[len(table):]).isdisjoint(set(table.group))
    assert grown.info["on_policy_windows"] == len(ws)
    assert np.array_equal(grown.features[:len(table)], table.features)


def test_fair_rules_score_their_own_rings_as_the_raw_window(data):
    """rule_ttc_beams and rule_progress keep rings of their own channels; sharing
    histories with other conditions, they score what the raw window says."""
    from study.closed_loop.fair_rules import BeamTTCRule, ProgressRule
    from study.closed_loop.lockstep import AlertSource, Condition, Policy, run_conditions

    _, cfg, _ = data
    seen = []
    ttc, prog = BeamTTCRule(ttc_s=3.0), ProgressRule(progress_m=2.0)

    def record(tick, active):
        x = tick.raw(50)
        if x is None:
            return
        live = np.flatnonzero(active)
        for rule, width in ((ttc, 10), (prog, 50)):
            rows = x[:, -width:, rule.channels].astype(np.float64)
            want = rule.score(rows)
            got = tick.prob[rule.idx]
            mask = np.isin(rule.idx, live) & tick.ready[rule.idx]
            seen.append(np.abs(got[mask] - want[rule.idx][mask]).max(initial=0.0))

    class Keep(AlertSource):  # keeps a 50-tick raw window for the check
        def reset(self, venv, idx, tick):
            super().reset(venv, idx, tick)
            tick.register_raw(50)

    conds = [Condition(Keep()), Condition(ttc.at(ttc.threshold_for(2.0), "t")),
             Condition(prog.at(prog.threshold_for(1.0), "p"))]
    run_conditions(cfg, 1, 6, conds, Policy("fallback"), on_tick=record)
    assert seen and max(seen) < 1e-9


def test_a_monitor_of_the_commands_and_a_history_drives_on_the_training_windows(data):
    """A drive whose source reads the commands carries them in its rows (the last command
    sent); with no response the on-policy windows are the simulator's offline windows,
    commands and history included, and a learned monitor of them drives and responds."""
    from navfail.data.simulated import build_sim_table, sim_windows
    from navfail.sim import simulate
    from study.closed_loop import train_monitor
    from study.closed_loop.adapt import collect

    class Silent(AlertSource):  # reads the commands, never alerts: the nominal drive
        reads_commands = True

    c, cfg, _ = data
    got = collect(cfg, 3, 4, Silent(), Policy("fallback"), horizon=50, stride=3,
                  window=10, history=50, command=True)
    ws = got.windows
    ref = sim_windows(simulate(cfg, 3, np.arange(4)), cfg, 10, 3, 50, True, 50)
    assert ws.raw.shape[1:] == ref.raw.shape[1:] == (50, 13)
    for e in range(4):  # the loop never ticks at an episode's last (terminal) state
        mine, theirs = ws.episode == e, ref.episode == e
        assert 0 <= theirs.sum() - mine.sum() <= 1
        n = int(mine.sum())
        assert np.array_equal(ws.raw[mine], ref.raw[theirs][:n])
        assert np.array_equal(ws.severity[mine], ref.severity[theirs][:n])
    small = SimConfig.from_dict({**OmegaConf.to_container(c.data, resolve=True),
                                 "n_episodes": 40})
    table = build_sim_table(simulate(small, 0), small, n_normal=1500, command=True,
                            history=50)
    src = train_monitor(table, OmegaConf.to_container(c.models.lr), "fixed", {}, 0,
                        0.5).make(0.5, "lr commands")
    assert src.reads_commands
    driven = collect(cfg, 3, 4, src, Policy("fallback"), horizon=50, stride=3, window=10,
                     history=50, command=True)
    assert driven.responding > 0 and np.isfinite(driven.windows.raw).all()
    with pytest.raises(ConfigError, match="reads the command channels"):
        run_conditions(cfg, 0, 2, [Condition(src)], Policy("fallback"),
                       command_channels=False)
