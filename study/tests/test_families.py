"""The hazard families experiment: its verdict's rule on constructed records, its checks,
and the whole pipeline on a few dozen episodes."""

import json
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from navfail.checks import ConfigError
from study.closed_loop.families_verdict import OUTCOMES, judge, mcnemar_p, mcnemar_power
from tests.conftest import config_dir

N = 1500


def _stored(learned_success, rule_success, learned_contact, rule_contact, gain=0.05,
            family="F1", seeds=3):
    """A stored families result with one family whose primary pair drove the given
    per-episode outcomes (the learned arm's seeds all alike)."""
    ep = {}
    for rid, (s, c) in ((3, (rule_success, rule_contact)), (4, (learned_success,
                                                               learned_contact))):
        ep[f"{family}__{rid}__success"] = np.asarray(s, float)
        ep[f"{family}__{rid}__contact"] = np.asarray(c, float)
        ep[f"{family}__{rid}__steps"] = np.full(len(s), 400.0)
        if rid == 4:
            for j in range(seeds):
                for k in ("success", "contact", "steps"):
                    ep[f"{family}__{rid}__seed{j}__{k}"] = ep[f"{family}__{rid}__{k}"]
    stored = {"settings": {"max_steps": 1000}, "dt": 0.1,
              "offline": {"xgb": [{"hsr": 0.9}]},
              "families": {family: {
                  "gate": {"gain": gain, "discordance": 0.1},
                  "records": [{"id": 3, "arm": "rule_ttc"}, {"id": 4, "arm": "xgb fixed",
                                                             "model": "xgb"}],
                  "primary": {"learned": "xgb fixed FPR 0.05", "rule": "rule_ttc ttc=2 s",
                              "learned_eligible": True, "learned_id": 4, "rule_id": 3,
                              "in_loop_fpr": 0.06, "shadow_fpr": 0.05}}}}
    return stored, ep


def _outcomes(n_better, n_worse, contact_extra=0, gain=0.05, family="F1"):
    rule = np.zeros(N)
    rule[: N // 2] = 1
    learned = rule.copy()
    learned[N // 2: N // 2 + n_better] = 1  # successes the rule missed
    learned[: n_worse] = 0  # and the other way
    rc = np.zeros(N)
    lc = np.zeros(N)
    lc[N - contact_extra:] = 1
    v = judge(*_stored(learned, rule, lc, rc, gain=gain, family=family))
    return v, v["rows"][0]


def test_the_rule_gives_each_outcome_by_its_template():
    v, r = _outcomes(80, 10)  # +4.7 pp, McNemar 80:10
    assert r["outcome"] == "learned wins" and v["status"] == "holds" and v["wins"] == ["F1"]
    _, r = _outcomes(10, 80)
    assert r["outcome"] == "rule wins"
    _, r = _outcomes(5, 5)  # the same success, a tight interval: the powered null
    assert r["outcome"] == "equivalent"
    _, r = _outcomes(80, 10, contact_extra=60)  # more successes, but 4 pp more contacts
    assert r["outcome"] == "rule wins"
    _, r = _outcomes(60, 40)  # +1.3 pp, p = 0.057, interval past +2 pp: neither
    assert r["outcome"] == "inconclusive" and r["p"] > 0.05 and r["success_diff"][2] > 0.02
    _, r = _outcomes(80, 10, gain=0.01)  # the oracle barely beats the rule: not tested
    assert r["outcome"] == "no headroom"
    assert set(OUTCOMES) >= {"learned wins", "rule wins", "equivalent", "inconclusive",
                             "no headroom"}


def test_a_learned_win_in_the_odometry_control_flags_a_leak():
    v, r = _outcomes(80, 10, family="C2")
    assert r["outcome"] == "learned wins" and v["leak"] and v["status"] == "does not hold"


def test_the_tests_are_the_textbook_ones():
    assert mcnemar_p(0, 0) == 1.0
    assert mcnemar_p(20, 20) == 1.0
    assert mcnemar_p(30, 10) == pytest.approx(0.002221, abs=1e-5)  # exact binomial
    # about 0.8 for 2 pp at alpha 0.0125 with 1,500 pairs at 5 % discordance; less with
    # more discordance or fewer pairs
    assert 0.75 < mcnemar_power(1500, 0.05, 0.02, 0.0125) < 0.85
    assert mcnemar_power(1500, 0.10, 0.02, 0.0125) < 0.6
    assert mcnemar_power(400, 0.05, 0.02, 0.0125) < 0.3


def _cfg(*over):
    with initialize_config_dir(str(config_dir("closed_loop")), version_base="1.3"):
        return compose("closed_loop_families", overrides=list(over))


@pytest.mark.parametrize(("over", "message"), [
    (["eval_seed=0"], "train_seeds, eval_seed: each part of the experiment drives its own"),
    (["eval_layout_seed=0"], "eval_layout_seed: must differ"),
    (["rules=[rule_nearest]"], "rules: unknown rule 'rule_nearest'"),
    (["learned=[rule_ttc]"], "learned: 'rule_ttc' is not a learned model"),
    (["+hazards.F5={}"], "hazards.F5: unknown setting"),
    (["hazards.F1.crossers=[3,1]"], "hazards.F1.crossers: must be [low, high]"),
    (["hazards.F3.latency_s=[0,2]"], "hazards.F3.latency_s: at most 8 ticks"),
])
def test_bad_settings_are_named_before_any_work(over, message):
    from study.closed_loop.families import check_config

    with pytest.raises(ConfigError, match=message.replace("[", r"\[")):
        check_config(_cfg(*over))


QUICK = ["train_seeds=[10]", "train_episodes=40", "rounds=1", "round_episodes=10",
         "pilot_seed=15", "pilot_episodes=20", "pilot_layout_seed=13000",
         "calibration_seed=14", "calibration_episodes=20", "calibration_layout_seed=12000",
         "eval_seed=11", "eval_episodes=30", "eval_layout_seed=11000", "max_steps=600",
         "data.windows.n_normal=2000", "models.mlp.max_epochs=3", "models.xgb.n_estimators=20"]


@pytest.mark.slow
def test_every_family_runs_end_to_end(tmp_path):
    """A few dozen episodes per family: the gate, training with an on-policy round, the
    operating points, the evaluation records, the verdict and the example bags."""
    from rosbags.highlevel import AnyReader

    from study.closed_loop.families import EPISODE_FIELDS, FAMILIES, run_families
    from study.closed_loop.families_verdict import judge

    cfg = _cfg(*QUICK, f"paths.cache_dir={tmp_path / 'cache'}")
    stored = run_families(cfg, tmp_path)
    assert list(stored["families"]) == list(FAMILIES)
    with np.load(tmp_path / "families_episodes.npz") as z:
        ep = dict(z)
    for f, res in stored["families"].items():
        assert res["gate"]["episodes"] == 20
        kinds = [r["kind"] for r in res["records"]]
        assert kinds[:3] == ["none", "always", "oracle"] and "learned" in kinds
        for r in res["records"]:
            for k in EPISODE_FIELDS:
                assert ep[f"{f}__{r['id']}__{k}"].shape == (30,)
        # every operating point was chosen on calibration episodes, not these
        assert {c["point"] for c in res["calibration"] if c["kind"] == "learned"} == {
            "FPR 0.02", "FPR 0.05", "FPR 0.1", "FPR 0.2"}
        pr = res["primary"]
        assert 0 <= pr["in_loop_fpr"] <= 1 and 0 <= pr["shadow_fpr"] <= 1
    v = judge(json.loads((tmp_path / "families.json").read_text()), ep)
    assert {r["outcome"] for r in v["rows"]} <= set(OUTCOMES)
    assert v["status"] in ("holds", "does not hold")
    f1 = next(b for b in stored["examples"] if "/F1/" in b)
    with AnyReader([Path(f1)]) as reader:
        topics = {c.topic for c in reader.connections}
        assert "/navfail/obstacles" in topics
        kinds = set()
        for con, _, raw in reader.messages([c for c in reader.connections
                                            if c.topic == "/navfail/obstacles"]):
            msg = reader.deserialize(raw, con.msgtype)
            kinds |= {round(m.color.r, 2) for m in msg.markers}
        assert 1.0 in kinds  # the moving disc, orange
    assert OmegaConf.to_container(cfg.hazards)["F1"]["crossers"] == [1, 1]


def test_the_script_runs_the_families_config_and_names_its_settings(capsys, monkeypatch):
    """``scripts/closed_loop.py --config-name closed_loop_families``: a setting the
    families config lacks is named against that config, before any work."""
    from tests.conftest import script_in_process

    code, _, err = script_in_process(
        "closed_loop", ["--config-name", "closed_loop_families", "eval_episode=3"], capsys,
        monkeypatch)
    assert code == 2 and "eval_episode: unknown setting of closed_loop_families; did you " \
        "mean" in err and "eval_episodes" in err, err[-800:]
    code, out, _ = script_in_process(
        "closed_loop", ["--config-name", "closed_loop_families", "--cfg", "job"], capsys,
        monkeypatch)
    assert code == 0 and "task_name: closed_loop_families" in out
