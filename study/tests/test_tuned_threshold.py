"""The sceptic's baseline: a cost-tuned threshold on log-loss training against the
weighted loss at the same false-positive rate, and the verdict rule that reads it."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from navfail.calibration import threshold_min_cost
from navfail.checks import ConfigError
from navfail.labels import CostLevels
from study.analyses import tuned_threshold
from study.analyses.verdicts import claim_tuned_threshold


def _total_cost(p, y, c, thr, fp_cost):
    alert = p >= thr
    return c[(y == 1) & ~alert].sum() + fp_cost * ((y == 0) & alert).sum()


@pytest.mark.parametrize("seed", range(5))
def test_the_tuned_threshold_has_the_least_cost_of_every_candidate(seed):
    """Brute force over every score (and above the top one): none costs less, and of the
    ties the tuned one alerts the least."""
    rng = np.random.default_rng(seed)
    n = 300
    p = np.round(rng.random(n), 2)  # ties on purpose
    y = (rng.random(n) < 0.3 + 0.4 * p).astype(np.int64)
    c = np.where(y == 1, rng.choice([1.0, 5.0, 25.0], n), 0.0)
    fp_cost = float(rng.choice([0.2, 1.0, 5.0]))
    thr = threshold_min_cost(p, y, c, fp_cost)
    cands = [*np.unique(p), np.nextafter(p.max(), np.inf)]
    costs = np.array([_total_cost(p, y, c, t, fp_cost) for t in cands])
    best = _total_cost(p, y, c, thr, fp_cost)
    assert best == pytest.approx(costs.min())
    fewest = min((p >= t).sum() for t, k in zip(cands, costs, strict=True)
                 if k == pytest.approx(costs.min()))
    assert (p >= thr).sum() == fewest


def test_the_tuned_threshold_refuses_bad_input():
    with pytest.raises(ConfigError, match="fp_cost"):
        threshold_min_cost([0.1, 0.9], [0, 1], [0.0, 5.0], fp_cost=-1.0)
    with pytest.raises(ConfigError, match="cost: shape"):
        threshold_min_cost([0.1, 0.9], [0, 1], [0.0], fp_cost=1.0)


def _data(n_episodes=200, per=30, seed=0):
    rng = np.random.default_rng(seed)
    n = n_episodes * per
    g = np.repeat(np.arange(n_episodes), per)
    r = rng.normal(size=n)
    y = (r + 0.7 * rng.normal(size=n) > 0.4).astype(np.int64)
    c = np.where(y == 1, np.where(rng.random(n) < 0.5, 5.0, 25.0), 0.0)
    t = SimpleNamespace(target=y, cost=c, group=g, levels=CostLevels())
    folds = [np.flatnonzero(g % 5 == k) for k in range(5)]
    return t, r, folds, rng


def _run(score, folds):
    return SimpleNamespace(folds=[{"test_idx": te, "proba": score[te]} for te in folds])


def _sigmoid(x):
    return 1.0 / (1.0 + np.exp(-x))


def test_a_better_ranking_wins_at_the_baselines_rate_and_a_shifted_copy_does_not():
    t, r, folds, rng = _data()
    base = _sigmoid(r + 1.2 * rng.normal(size=len(r)))
    rule = _sigmoid(r + 2.0 * rng.normal(size=len(r)))
    better = _sigmoid(r + 0.2 * rng.normal(size=len(r)) + 1.0)
    # a false alarm at 10 puts the baseline's tuned point mid-curve
    got = tuned_threshold.compare(t, _run(base, folds), _run(better, folds), _run(rule, folds),
                                  fp_cost=10.0, n_boot=300, seed=0)
    s = got["sides"]
    assert 0.05 < s["log_loss_tuned"]["fpr"] < 0.5
    assert s["weighted_at_fpr"]["d_hsr"]["lo"] > 0.02
    assert abs(s["weighted_at_fpr"]["fpr"] - s["log_loss_tuned"]["fpr"]) < 0.03
    assert s["rule_at_fpr"]["d_hsr"]["hi"] < 0  # the weaker rule loses at the same rate
    # the same ranking shifted (what a weighted loss can do alone) gains nothing there
    shifted = _sigmoid(np.log(base / (1 - base)) + 1.5)
    got = tuned_threshold.compare(t, _run(base, folds), _run(shifted, folds),
                                  _run(rule, folds), fp_cost=10.0, n_boot=300, seed=0)
    d = got["sides"]["weighted_at_fpr"]["d_hsr"]
    assert abs(d["diff"]) < 0.01 and d["lo"] <= 0 <= d["hi"]
    # and its own cost-tuned threshold costs what the baseline's does
    assert got["sides"]["weighted_tuned"]["cost_per_episode"] == pytest.approx(
        got["sides"]["log_loss_tuned"]["cost_per_episode"], rel=0.02)


def test_no_fold_is_judged_at_a_threshold_its_own_labels_chose():
    """Flipping the labels of fold 0 changes the thresholds of the other folds, never
    fold 0's own (the scores stay fixed here: a model retrained on the flipped labels
    would move them, the indirect path the module docstring names)."""
    t, r, folds, rng = _data(n_episodes=100)
    base = _sigmoid(r + rng.normal(size=len(r)))
    runs = [_run(base, folds)] * 3
    a = tuned_threshold.compare(t, *runs, fp_cost=1.0, n_boot=10, seed=0)
    flipped = SimpleNamespace(**vars(t))
    flipped.target = t.target.copy()
    flipped.target[folds[0]] = 1 - flipped.target[folds[0]]
    flipped.cost = np.where(flipped.target == 1, np.maximum(t.cost, 5.0), 0.0)
    b = tuned_threshold.compare(flipped, *runs, fp_cost=1.0, n_boot=10, seed=0)
    for side in tuned_threshold.SIDES:
        ta, tb = a["sides"][side]["thresholds"], b["sides"][side]["thresholds"]
        assert ta[0] == tb[0], side
    moved = a["sides"]["log_loss_tuned"]["thresholds"][1:]
    assert moved != b["sides"]["log_loss_tuned"]["thresholds"][1:]


def _facts(intervals):
    side = {"hsr": 0.9, "fpr": 0.3, "d_hsr": {"diff": 0.0, "lo": 0.0, "hi": 0.0}}
    return {"tuned_threshold": {"facts": {"weighting": "fixed", "fp_cost": 1.0, "models": {
        m: {"sides": {"log_loss_tuned": side, "rule_at_fpr": side, "weighted_at_fpr": {
            **side, "d_hsr": {"diff": (lo + hi) / 2, "lo": lo, "hi": hi}}}}
        for m, (lo, hi) in intervals.items()}}}}


@pytest.mark.parametrize(("intervals", "status"), [
    ({"lr": (0.01, 0.03), "xgb": (0.002, 0.01)}, "holds"),
    ({"lr": (0.01, 0.03), "xgb": (-0.01, 0.01)}, "holds partly"),
    ({"lr": (0.01, 0.03), "xgb": (-0.03, -0.01)}, "holds partly"),
    ({"lr": (-0.01, 0.03), "xgb": (-0.03, -0.01)}, "does not hold"),
])
def test_the_verdict_follows_its_rule(intervals, status):
    v = claim_tuned_threshold(_facts(intervals))
    assert v["status"] == status
    assert claim_tuned_threshold({}) is None
