"""The lockstep closed loop: same trajectories as step by step, policies, rules, oracle,
Pareto set and the verdict rule."""

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from navfail.experiments.analyses.verdicts import frontier_verdict
from navfail.experiments.closed_loop.lockstep import (
    AlertSource,
    LearnedMonitor,
    OracleMonitor,
    Policy,
    RuleMonitor,
    pareto,
    run_lockstep,
    summarize,
)
from navfail.experiments.closed_loop.step_loop import run_episode
from navfail.sim import SimConfig
from navfail.sim.env import NavigationEnv
from tests.conftest import ROOT

N = 8


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    """The collision-inclusive config and a small LR monitor trained on it."""
    from navfail.data.load import load_table
    from navfail.experiments.closed_loop import train_monitor

    with initialize_config_dir(str(ROOT / "configs"), version_base="1.3"):
        c = compose("closed_loop", overrides=["data.n_episodes=60",
                                              "data.windows.n_normal=1500", "model=lr",
                                              "model.max_epochs=5"])
    data = OmegaConf.to_container(c.data, resolve=True)
    cfg = SimConfig.from_dict(data)
    table = load_table(data, 0, tmp_path_factory.mktemp("cache"))
    monitor, *_ = train_monitor(table, OmegaConf.to_container(c.model), "fixed",
                                             {}, 0, 0.5)
    return cfg, monitor


class _BatchedCall(LearnedMonitor):
    """The raw-window path (one batched TorchScript call a tick) for a feature monitor."""

    def reset(self, venv):
        super().reset(venv)
        self.stats = None


class _Shadow(LearnedMonitor):
    """Drives the loop with ``lead`` and scores the same rows with ``other`` on the side:
    ``gap`` is the largest difference of their probabilities on the windows both scored."""

    def __init__(self, lead: LearnedMonitor, other: LearnedMonitor) -> None:
        super().__init__(lead.monitor, lead.threshold, lead.name)
        self.lead, self.other, self.gap, self.scored = lead, other, 0.0, 0

    def reset(self, venv):
        self.lead.reset(venv)
        self.other.reset(venv)

    def observe(self, venv, rows, active):
        above, p, ready = self.lead.observe(venv, rows, active)
        _, q, ready_other = self.other.observe(venv, rows, active)
        assert (ready == ready_other).all()
        self.gap = max(self.gap, float(np.abs(p - q)[ready].max(initial=0.0)))
        self.scored += int(ready.sum())
        return above, p, ready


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
    slow = run_lockstep(cfg, 1, N, RuleMonitor(100.0), Policy("scale", 0.5))  # always on
    assert (slow.slowed == slow.steps - 1).all()
    assert slow.steps.sum() > base.steps.sum()  # half speed: longer episodes
    stop = run_lockstep(cfg, 1, N, RuleMonitor(100.0), Policy("stop_rotate"))
    assert not stop.reached.any()  # never moves forward
    deb = run_lockstep(cfg, 1, N, LearnedMonitor(monitor, 0.5, "lr"), Policy("scale", 0.3, 3, 5))
    plain = run_lockstep(cfg, 1, N, LearnedMonitor(monitor, 0.5, "lr"), Policy("scale", 0.3))
    assert deb.slowed.sum() != plain.slowed.sum()
    graded = run_lockstep(cfg, 1, N, LearnedMonitor(monitor, 0.5, "lr"), Policy("graded", 0.3))
    assert 0 < graded.slowed.sum() and not np.allclose(graded.slowed, np.round(graded.slowed))
    oracle = run_lockstep(cfg, 1, N, OracleMonitor(50), Policy())
    high = run_lockstep(cfg, 1, N, OracleMonitor(50, min_level=2), Policy())
    assert oracle.slowed.sum() > high.slowed.sum() > 0  # near-misses are a subset of failures
    with pytest.raises(ValueError, match="graded needs a learned monitor"):
        run_lockstep(cfg, 1, N, RuleMonitor(1.0), Policy("graded"))


def test_policy_validation():
    with pytest.raises(ValueError, match=r"policy\.mode: unknown 'brake'"):
        Policy("brake")
    with pytest.raises(ValueError, match=r"policy\.on_ticks"):
        Policy(on_ticks=0)


def test_summary_pareto_and_verdict():
    rng = np.random.default_rng(0)

    class Out:
        steps = rng.integers(100, 500, 50)
        collided = rng.random(50) < 0.2
        reached = ~collided & (rng.random(50) < 0.8)
        near_miss_steps = rng.integers(0, 10, 50)
        slowed = np.zeros(50)

    s = summarize(Out(), 0.1, n_boot=500)
    lo, hi = s["episodes_in_contact_ci95"]
    assert lo <= s["episodes_in_contact"] <= hi and s["goal_rate_ci95"][0] <= s["goal_rate"]

    def rec(name, kind, w, c, g):
        return {"name": name, "kind": kind, "weighting": w, "policy": "scale x0.3",
                "episodes_in_contact": c, "goal_rate": g}

    recs = [rec("none", "none", None, 40, 0.80), rec("rule", "rule", None, 30, 0.78),
            rec("cb", "learned", "class_balanced", 25, 0.77),
            rec("fx", "learned", "fixed", 15, 0.76), rec("fx2", "learned", "fixed", 5, 0.40)]
    assert pareto(recs) == [True, True, True, True, True]
    assert pareto([*recs, rec("dom", "rule", None, 50, 0.5)])[-1] is False
    v = frontier_verdict(recs, 0.05)
    assert v["best"][0]["cost-sensitive monitor"]["name"] == "fx"
    assert v["floor_met"]  # 15 <= 40 / 2 at goal rate >= 0.75
    assert v["goal_floors"][1:] == [0.6, 0.5, 0.4, 0.3, 0.2]
    assert v["best"][4]["cost-sensitive monitor"]["name"] == "fx2"  # 5 contacts at >= 0.3
    assert v["cost_sensitive_better_floors"] == 6 and v["learned_beats_rule_floors"] == 6
    # the claim reads the configured tolerance from the analysis' facts, not a typed 0.05
    from navfail.experiments.analyses import REGISTRY
    from navfail.experiments.analyses.verdicts import claim_closed_loop

    wide = frontier_verdict(recs, 0.1)
    got = claim_closed_loop({"closed_loop": {"facts": {"verdict": wide}}})
    assert "within 0.1 of no monitor" in got["claim"] and wide["tolerance"] == 0.1
    owners = [a.name for a in REGISTRY if claim_closed_loop in a.claims]
    assert owners == ["closed_loop"]


def test_fallback_always_on_is_the_primary_controller(setup):
    """An alert that never goes off hands every tick to the fallback controller: the
    episodes are then exactly those of the same scenario simulated with the primary
    study's controller; an alert that never comes on changes nothing."""
    from dataclasses import replace

    from navfail.sim import slots as L
    from navfail.sim.vector_env import VectorNavigation

    cfg, _ = setup
    fb = run_lockstep(cfg, 1, N, RuleMonitor(100.0), Policy("fallback"))
    primary = replace(cfg, controller=SimConfig().controller)
    ref = run_lockstep(primary, 1, N, AlertSource(), Policy())
    # the fallback runs at nominal gains: compare the episodes whose scenario has them
    p = VectorNavigation(cfg, 1, np.arange(N)).params
    nominal = (p[:, L.P_REP_SCALE] == 1.0) & (p[:, L.P_SPEED_SCALE] == 1.0)
    assert 0 < nominal.sum() < N
    for field in ("steps", "collided", "near_miss_steps"):
        assert getattr(fb, field)[nominal].tolist() == getattr(ref, field)[nominal].tolist()
    assert (fb.slowed == fb.steps - 1).all()
    never = run_lockstep(cfg, 1, N, RuleMonitor(1e-9), Policy("fallback"))
    base = run_lockstep(cfg, 1, N, AlertSource(), Policy())
    assert never.steps.tolist() == base.steps.tolist() and never.slowed.sum() == 0
    assert fb.steps.tolist() != base.steps.tolist()  # the fallback does change the path


def test_closed_loop_settings_are_declared_on_their_fields():
    """Each closed-loop setting's rule is on its field: a bad entry of any list is
    refused by the setting's name before any work."""
    from omegaconf import OmegaConf

    from navfail.checks import ConfigError
    from navfail.experiments.closed_loop import check_config
    from navfail.experiments.closed_loop.experiment import ClosedLoopSettings
    from tests.conftest import ROOT

    base = OmegaConf.load(ROOT / "configs" / "closed_loop.yaml")
    keys = {f for f in ClosedLoopSettings.__dataclass_fields__}
    assert keys <= set(base), keys - set(base)  # every declared setting is in the config
    from navfail.cli import data_config

    for key, bad, message in (("oracle_levels", [1, 4], "oracle_levels: must be an integer in "
                               "[1, 3], got 4"),
                              ("rule_distances", [0.5, 0], "rule_distances: must be a finite "
                               "number > 0, got 0"),
                              ("policies", ["scale", "hover"], "policies: unknown 'hover'"),
                              ("debounce", [[1, 0]], "debounce: must be an integer >= 1"),
                              ("speed_scale", 1.5, "speed_scale: must be a finite number in")):
        cfg = OmegaConf.merge(base, {"data": data_config("sim_collision", ROOT / "configs"),
                                     "model": {"_target_": "navfail.models.LightningEstimator",
                                               "arch": "lr"}, key: bad})
        with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]")):
            check_config(cfg)
