"""The continuous frontier: a method against class-balanced training at the method's own
false-positive rate, and the verdict rule that reads it."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from navfail.labels import CostLevels
from navfail.metrics.functional import episode_sums, paired_episode_bootstrap
from study.analyses import frontier, verdicts
from study.analyses.verdicts import RULE_CHANGES


def _data(seed: int = 0, n_episodes: int = 200, per: int = 30):
    """Episodes of windows: a latent risk r, positives (cost 5 or 25) where r is high."""
    rng = np.random.default_rng(seed)
    n = n_episodes * per
    g = np.repeat(np.arange(n_episodes), per)
    r = rng.normal(size=n)
    y = (r + 0.7 * rng.normal(size=n) > 0.4).astype(np.int64)
    c = np.where(y == 1, np.where(rng.random(n) < 0.5, 5.0, 25.0), 0.0).astype(np.float32)
    t = SimpleNamespace(target=y, cost=c, group=g, levels=CostLevels())
    # five folds by episode, each with a fifth of its training episodes for calibration
    folds = []
    for k in range(5):
        test = np.flatnonzero(g % 5 == k)
        cal = np.flatnonzero(g % 5 == (k + 1) % 5)
        folds.append((test, cal))
    return t, r, folds


def _run(score: np.ndarray, folds) -> SimpleNamespace:
    return SimpleNamespace(folds=[{"test_idx": te, "proba": score[te], "cal_idx": ca,
                                   "cal_proba": score[ca]} for te, ca in folds])


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-x))


def test_a_shifted_copy_of_the_reference_is_an_operating_point_effect():
    """Same ranking, a lower threshold: at the method's own FPR the class-balanced model
    alerts on the same windows, so the gain is the operating point and nothing else."""
    t, r, folds = _data()
    rng = np.random.default_rng(1)
    noisy = r + rng.normal(size=len(r))
    ref, method = _sigmoid(noisy - 1.0), _sigmoid(noisy + 0.5)  # a monotone shift
    cmp = frontier.at_method_fpr(t, _run(method, folds), _run(ref, folds), n_boot=300,
                                 seed=0)
    assert cmp["method"]["recall"] > 0.8  # the shifted model does catch more at 0.5 ...
    raw = (ref >= 0.5)[t.target == 1].mean()
    assert cmp["method"]["recall"] - raw > 0.3  # ... than the reference at 0.5
    assert abs(cmp["d_recall"]["diff"]) < 0.02  # but not at the same rate
    assert cmp["d_recall"]["lo"] <= 0 <= cmp["d_recall"]["hi"]
    assert cmp["kind"] == frontier.OPERATING_POINT
    assert abs(cmp["reference"]["fpr"] - cmp["method"]["fpr"]) < 0.03


def test_a_better_ranking_is_a_ranking_gain_at_every_rate():
    t, r, folds = _data()
    rng = np.random.default_rng(2)
    ref = _sigmoid(r + 1.5 * rng.normal(size=len(r)))  # the weaker ranking
    for shift in (-1.0, 0.0, 1.0):  # whatever the method's operating point
        method = _sigmoid(r + 0.2 * rng.normal(size=len(r)) + shift)
        cmp = frontier.at_method_fpr(t, _run(method, folds), _run(ref, folds), n_boot=300,
                                     seed=0)
        assert cmp["kind"] == frontier.RANKING_GAIN, shift
        assert cmp["d_recall"]["lo"] > 0.05
        # the other way round, the weaker ranking never gains
        back = frontier.at_method_fpr(t, _run(ref, folds), _run(method, folds),
                                      n_boot=300, seed=0)
        assert back["kind"] == frontier.OPERATING_POINT and back["d_recall"]["hi"] < 0
    # collisions only: the same comparison on the cost-25 windows
    cmp = frontier.at_method_fpr(t, _run(method, folds), _run(ref, folds), n_boot=300,
                                 seed=0, severity="collision")
    assert cmp["severity"] == "collision" and cmp["kind"] == frontier.RANKING_GAIN
    assert "collision recall" in frontier.describe(cmp, "fixed")


def test_the_comparison_refuses_runs_on_other_folds_and_unknown_severities():
    t, r, folds = _data(n_episodes=50)
    a = _run(_sigmoid(r), folds)
    b = _run(_sigmoid(r), folds[1:] + folds[:1])
    with pytest.raises(ValueError, match="different test episodes"):
        frontier.at_method_fpr(t, a, b, n_boot=10, seed=0)
    with pytest.raises(ValueError, match="severity: 'near_miss'; allowed"):
        frontier.at_method_fpr(t, a, a, n_boot=10, seed=0, severity="near_miss")


def test_the_paired_bootstrap_is_the_resampled_difference_of_the_episode_sums():
    t, r, _ = _data(n_episodes=60)
    p, q = _sigmoid(r), _sigmoid(r + np.random.default_rng(3).normal(size=len(r)))
    sa, sb = (episode_sums(x, t.target, t.cost, t.group) for x in (p, q))
    d = paired_episode_bootstrap(sa, sb, n_boot=500, seed=4)
    hsr = lambda s: s["detected"].sum() / s["high"].sum()  # noqa: E731
    assert d["hsr"]["diff"] == pytest.approx(hsr(sb) - hsr(sa))
    assert d["hsr"]["lo"] < d["hsr"]["diff"] < d["hsr"]["hi"]
    # the same episodes drawn for both: resampling a method against itself gives zero
    same = paired_episode_bootstrap(sa, sa, n_boot=100, seed=4)
    assert all(same[m][k] == 0.0 for m in same for k in ("diff", "lo", "hi"))
    with pytest.raises(ValueError, match="same episodes on both sides"):
        paired_episode_bootstrap(sa, {k: v[:-1] for k, v in sb.items()})


def _cmp(lo: float, fpr: float = 0.4) -> dict:
    return {"target_fpr": fpr, "calibrated": True, "severity": "high_severity",
            "reference": {"recall": 0.96, "fpr": fpr}, "method": {"recall": 0.97, "fpr": fpr},
            "d_recall": {"diff": lo + 0.01, "lo": lo, "hi": lo + 0.02},
            "kind": frontier.frontier_kind({"d_recall": {"lo": lo}})}


def test_verdicts_judge_gains_on_the_continuous_frontier_or_say_not_tested():
    abl = {"ablation": {"facts": {
        "class_balanced": {"hsr": 0.85, "missed_cost": 1900.0, "fpr": 0.14},
        "fixed": {"hsr": 0.985, "missed_cost": 300.0, "fpr": 0.33},
        "adaptive": {"hsr": 0.998, "missed_cost": 80.0, "fpr": 0.5}}}}

    def status(results: dict) -> dict[str, str]:
        return {v["claim"][:20]: v["status"] for v in verdicts(results)}

    # no comparison at the method's FPR in these results: the rule cannot be applied
    got = status(abl)
    assert got["Fixed weighting rais"] == got["The adaptive extensi"] == "not tested"
    both = {"fixed": _cmp(0.01), "adaptive": _cmp(0.01, 0.5)}
    got = status(abl | {"matched_fpr": {"facts": {"at_method_fpr": both}}})
    assert got["Fixed weighting rais"] == got["The adaptive extensi"] == "holds"
    both["fixed"] = _cmp(-0.01)  # class-balanced reaches it by moving its threshold
    out = {v["claim"][:20]: v for v in verdicts(abl | {"matched_fpr": {"facts": {
        "at_method_fpr": both}}})}
    assert out["Fixed weighting rais"]["status"] == "operating-point effect"
    assert "class-balanced at fixed's FPR (0.400" in out["Fixed weighting rais"]["evidence"]
    assert out["The adaptive extensi"]["status"] == "holds"


def test_rule_changes_are_listed_in_the_report():
    from study.report.reproduction import render

    meta = {"command": "c", "profile": "p", "seed": 0, "n_folds": 5, "wall_s": 1.0,
            "peak_rss_mb": 1.0, "machine": "m"}
    out = render({}, [{"claim": "c", "status": "holds", "evidence": "e"}], [], meta, "f",
                 "rule", RULE_CHANGES)
    assert "### Rule changes" in out
    assert all(r["change"] in out for r in RULE_CHANGES)
    # a report assembled from stored results says so, instead of a run time
    assert "This invocation computed nothing: it assembled the stored results" in out
    fresh = render({"a": {"tables": {}, "reused": False}}, [], [("a", "A")], meta, "f")
    assert "This invocation took 1 s" in fresh


def _crc(cells: dict[str, tuple[float, float]]) -> dict:
    """Guarantee facts where each model's (cost-sensitive, class-balanced) share of the
    splits with the fewer false alarms is given."""
    comp = {m: {"0.01": {"cost_sensitive": "fixed", "fpr_cost_sensitive": 0.1,
                         "fpr_class_balanced": 0.2, "cost_sensitive_share": a,
                         "class_balanced_share": b}}
            for m, (a, b) in cells.items()}
    guarantee = {"cells": 4, "infeasible": 0, "worst_excess": -0.001,
                 "worst": {"model": "lr", "weighting": "fixed", "alpha": 0.01,
                           "loss": "missed_cost"}, "n_calibration_episodes": 100}
    return {"guarantees": {"facts": {"guarantee": guarantee,
                                     "cost_sensitive_against_class_balanced": comp}}}


def test_the_guarantee_and_its_false_alarms_are_two_verdicts():
    def status(cells: dict) -> dict[str, str]:
        return {v["claim"][19:41]: v["status"] for v in verdicts(_crc(cells))}

    got = status({"lr": (0.97, 0.03), "xgb": (0.5, 0.5)})
    assert got == {"Conformal risk control": "holds", "At equal guaranteed ri": "holds"}
    assert status({"lr": (0.97, 0.03), "xgb": (0.02, 0.98)})["At equal guaranteed ri"] == (
        "holds partly")
    assert status({"lr": (0.5, 0.5), "xgb": (0.02, 0.98)})["At equal guaranteed ri"] == (
        "does not hold")


def test_the_best_cost_sensitive_weighting_is_set_against_class_balanced_split_by_split():
    from study.analyses.guarantees import _cs_against_cb

    cb = np.full((4, 1), 0.20)  # four splits, one alpha
    fpr = {("lr", "class_balanced", "missed_cost"): cb,
           ("lr", "fixed", "missed_cost"): cb - 0.05,  # mean 0.15, fewer on every split
           ("lr", "adaptive", "missed_cost"): np.array([[0.05], [0.05], [0.05], [0.30]])}
    runs = [{"model": "lr", "weightings": ["class_balanced", "fixed", "adaptive"]}]
    # adaptive has the lowest mean (0.1125), so it is the one compared: it pays fewer
    # false alarms on 3 of the 4 splits, short of a clear win
    got = _cs_against_cb(runs, ["missed_cost"], [0.01], fpr)["lr"]["0.01"]
    assert got["cost_sensitive"] == "adaptive" and got["cost_sensitive_share"] == 0.75
    assert got["class_balanced_share"] == 0.25
    fpr[("lr", "adaptive", "missed_cost")] = cb + 0.1
    got = _cs_against_cb(runs, ["missed_cost"], [0.01], fpr)["lr"]["0.01"]
    assert got["cost_sensitive"] == "fixed" and got["cost_sensitive_share"] == 1.0


def test_importance_reads_every_tree_model_and_training():
    def facts(ranks: dict[str, tuple[int, int]]) -> dict:
        out = {}
        for key, (a, b) in ranks.items():
            out[key] = {"rank": {"min_range_current": a, "sensor_noise": b},
                        "importance": {"min_range_current": 0.1, "sensor_noise": 0.05},
                        "top": ["x", "y", "z"]}
        return {"importance": {"facts": out}}

    def status(ranks: dict) -> str:
        return next(v["status"] for v in verdicts(facts(ranks))
                    if v["claim"].startswith("The dominant features"))

    assert status({"rf/standard": (1, 2), "xgb/cost_sensitive": (2, 1)}) == "holds"
    # the class-balanced forest alone would say "does not hold"
    assert status({"rf/standard": (5, 20), "rf/cost_sensitive": (1, 12)}) == "holds partly"
    assert status({"rf/standard": (5, 20), "xgb/standard": (4, 9)}) == "does not hold"


def test_a_uci_model_that_scores_as_alerting_on_everything_is_an_operating_point():
    def facts(cs: dict) -> dict:
        std = {"hsr": 0.70, "f1": 0.79, "fpr": 0.2, "cw_f1": 0.85}
        triv = {"hsr": 1.0, "f1": 0.815, "fpr": 1.0, "cw_f1": 0.954}
        return {"uci": {"facts": {"lr/standard/stratified": std, "lr/standard/blocked": std,
                                  "lr/cost_sensitive/stratified": cs,
                                  "lr/cost_sensitive/blocked": cs,
                                  "all_positive/stratified": triv}}}

    def uci(cs: dict) -> dict:
        return next(v for v in verdicts(facts(cs)) if "SCITOS" in v["claim"])

    got = uci({"hsr": 1.0, "f1": 0.817, "fpr": 0.977, "cw_f1": 0.954})
    assert got["status"] == "operating-point effect" and "within 0.005" in got["evidence"]
    got = uci({"hsr": 0.999, "f1": 0.90, "fpr": 0.3, "cw_f1": 0.97})  # better than trivial
    assert got["status"] == "holds"


def test_the_strata_sentence_is_computed_from_the_numbers():
    from study import paper

    d = {f"{v}/{b}": 0.0 for v in ("proximity", "velocity", "sensing") for b in ("low", "high")}
    d |= {"proximity/low": 0.131, "velocity/high": 0.076, "sensing/low": 0.027}
    got = next(v for v in verdicts({"strata": {"facts": {k: {"d_hsr": x}
                                                         for k, x in d.items()}}})
               if v["claim"].startswith("Adaptive gains"))
    ratio = 0.076 / paper.TABLE8[("velocity", "high")]["d_hsr"]
    assert got["status"] == "holds partly"
    assert f"velocity/high {ratio:.2f}x" in got["evidence"] and ratio > 1
