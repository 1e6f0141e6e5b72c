"""Conformal risk control of the missed consequence cost (navfail.calibration)."""

import itertools

import numpy as np
import pytest

from navfail.calibration import crc_split_check, crc_threshold, episode_losses, threshold_for_fpr

ALPHAS = [0.005, 0.01, 0.02, 0.05]


def _synthetic(n_ep: int = 400, seed: int = 0):
    """Episodes of 5-29 windows, costs 0/1/5/25, scores that separate them imperfectly,
    with ties (scores rounded to 1/200)."""
    rng = np.random.default_rng(seed)
    ep = np.repeat(np.arange(n_ep), rng.integers(5, 30, n_ep))
    cost = rng.choice([0.0, 1.0, 5.0, 25.0], size=len(ep), p=[0.6, 0.2, 0.15, 0.05])
    y = (cost > 0).astype(int)
    p = np.round(1 / (1 + np.exp(-(rng.normal(size=len(ep)) + 1.5 * y))) * 200) / 200
    return p, cost, y, ep


def _bound(p, cost, ep, t, loss="missed_cost"):
    """The CRC bound at threshold t, straight from the definition."""
    eps = np.unique(ep)
    hi = 5.0 if loss == "missed_high_severity" else 0.0
    losses = [np.mean(np.where((p[ep == e] < t) & (cost[ep == e] >= hi), cost[ep == e], 0.0))
              / 25.0 for e in eps]
    n = len(eps)
    return n / (n + 1) * np.mean(losses) + 1 / (n + 1)


@pytest.mark.parametrize("loss", ["missed_cost", "missed_high_severity"])
def test_threshold_is_the_largest_whose_bound_holds(loss):
    p, cost, _, ep = _synthetic(n_ep=120, seed=3)
    for alpha in (0.01, 0.03, 0.1):
        r = crc_threshold(p, cost, ep, alpha, loss=loss)
        assert _bound(p, cost, ep, r.threshold, loss) <= alpha + 1e-12
        assert np.isclose(r.bound, _bound(p, cost, ep, r.threshold, loss))
        above = np.unique(p[p > r.threshold])
        if len(above):  # the next candidate up breaks the bound
            assert _bound(p, cost, ep, above[0], loss) > alpha


def test_threshold_rises_with_alpha():
    p, cost, _, ep = _synthetic(seed=1)
    thr = [crc_threshold(p, cost, ep, a).threshold for a in np.linspace(0.003, 0.2, 30)]
    assert all(b >= a for a, b in itertools.pairwise(thr))
    assert thr[-1] > thr[0]


def test_guarantee_holds_on_synthetic_scores():
    p, cost, y, ep = _synthetic()
    for loss in ("missed_cost", "missed_high_severity"):
        r = crc_split_check(p, cost, y, ep, ALPHAS, n_splits=400, seed=5, loss=loss)
        assert r["n_calibration_episodes"] == 200
        mean = r["realized_risk"].mean(axis=0)
        assert (mean <= np.array(ALPHAS) + 0.002).all(), (loss, mean)
        # and it is not vacuous: the risk is spent, alarms fall as alpha grows
        assert mean[-1] > 0.5 * ALPHAS[-1]
        assert np.all(np.diff(r["fpr"].mean(axis=0)) < 0)


def test_guarantee_holds_on_a_small_simulated_dataset():
    from sklearn.linear_model import LogisticRegression

    from navfail.data.simulated import build_sim_table
    from navfail.sim import SimConfig, simulate

    cfg = SimConfig.from_dict({"n_episodes": 200})
    t = build_sim_table(simulate(cfg, 2), cfg, n_normal=3000)
    train = t.group < 60  # episodes 0-59 train the scorer; the rest are exchangeable
    clf = LogisticRegression(max_iter=500).fit(t.features[train], t.target[train])
    p = clf.predict_proba(t.features[~train])[:, 1]
    r = crc_split_check(p, t.cost[~train], t.target[~train], t.group[~train], [0.02, 0.05],
                        n_splits=300, seed=0)
    mean = r["realized_risk"].mean(axis=0)
    assert (mean <= np.array([0.02, 0.05]) + 0.002).all(), mean


def test_alpha_below_the_floor_names_the_calibration_size_it_needs():
    p, cost, _, ep = _synthetic(n_ep=50)
    with pytest.raises(ValueError, match=r"below the attainable floor 1/\(n\+1\) = 0\.01961 "
                                         r"of n = 50 .* needs at least 99 calibration"):
        crc_threshold(p, cost, ep, 0.01)
    r = crc_split_check(p, cost, np.zeros_like(ep), ep, [0.01, 0.1], n_splits=3)
    assert np.isnan(r["threshold"][:, 0]).all() and not np.isnan(r["threshold"][:, 1]).any()


@pytest.mark.parametrize("kwargs, msg", [
    ({"alpha": 0.0}, r"calibration.alpha: must be a finite number in \(0, 1\)"),
    ({"alpha": 0.05, "loss": "worst"}, "calibration.loss: unknown 'worst'; allowed: "
                                       "missed_cost, missed_high_severity"),
])
def test_bad_settings_are_clear_errors(kwargs, msg):
    p, cost, _, ep = _synthetic(n_ep=50)
    with pytest.raises(ValueError, match=msg):
        crc_threshold(p, cost, ep, **kwargs)
    with pytest.raises(ValueError, match=r"cost: must lie in \[0, 25\]"):
        episode_losses(np.array([30.0]), np.array([0]))


def test_target_fpr_threshold_never_exceeds_its_budget():
    p, _, y, _ = _synthetic(n_ep=100)
    for target in (0.0, 0.05, 0.3):
        t = threshold_for_fpr(p, y, target)
        assert ((p >= t) & (y == 0)).sum() / (y == 0).sum() <= target
