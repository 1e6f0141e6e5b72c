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


def test_the_hoeffding_bentkus_p_value_is_the_smaller_of_its_two_bounds_brute_force():
    """Against the two tails written out term by term: Bentkus's e * sum_{k <= ceil(n r)}
    C(n, k) a^k (1 - a)^(n - k), and Hoeffding's exp(-n KL(min(r, a) || a))."""
    from math import ceil, comb, e, exp, log

    from navfail.calibration import hb_pvalue

    for n, a in ((50, 0.1), (200, 0.02), (37, 0.3)):
        risks = np.array([0.0, 0.5 * a, a - 1e-3, a, 2 * a, 0.9])
        got = hb_pvalue(risks, n, a)
        for r, g in zip(risks, got, strict=True):
            k = ceil(n * r - 1e-9)
            bentkus = e * sum(comb(n, i) * a ** i * (1 - a) ** (n - i) for i in range(k + 1))
            m = min(r, a)
            kl = (m * log(m / a) if m > 0 else 0.0) + (1 - m) * log((1 - m) / (1 - a))
            assert g == pytest.approx(min(bentkus, exp(-n * kl), 1.0), rel=1e-9), (n, a, r)
    # a risk at or above alpha is never rejected
    assert (hb_pvalue(np.array([0.1, 0.2]), 1000, 0.1) > 0.5).all()


def test_ltt_is_fixed_sequence_testing_from_the_most_alarms():
    from navfail.calibration import hb_pvalue, ltt_threshold

    p, cost, _, ep = _synthetic(n_ep=300, seed=4)
    n = len(np.unique(ep))
    for alpha, delta in ((0.02, 0.1), (0.05, 0.05), (0.1, 0.2)):
        r = ltt_threshold(p, cost, ep, alpha, delta)
        cands = np.r_[np.unique(p), 1.0]
        risks = np.array([_bound(p, cost, ep, t) * (n + 1) / n - 1 / n for t in cands])
        pv = hb_pvalue(risks, n, alpha)
        # every candidate up to the chosen one is rejected, the next one is not
        j = int(np.flatnonzero(cands == r.threshold)[0])
        assert (pv[: j + 1] <= delta).all() and (j + 1 == len(cands) or pv[j + 1] > delta)
        assert r.p_value <= delta and r.empirical_risk == pytest.approx(risks[j])
        crc = crc_threshold(p, cost, ep, alpha)
        assert r.threshold <= crc.threshold  # the stronger guarantee alerts more


def test_ltt_exceeds_alpha_on_at_most_about_delta_of_the_splits_and_crc_more_often():
    p, cost, y, ep = _synthetic(n_ep=600, seed=6)
    r = crc_split_check(p, cost, y, ep, [0.02, 0.05], n_splits=300, seed=2, delta=0.1)
    ltt = (r["ltt_realized_risk"] > np.array([0.02, 0.05])).mean(axis=0)
    crc = (r["realized_risk"] > np.array([0.02, 0.05])).mean(axis=0)
    assert (ltt <= 0.1).all(), ltt
    assert (crc > ltt).all() and (crc > 0.05).all(), crc  # CRC bounds the mean only
    assert (r["ltt_fpr"] >= r["fpr"] - 1e-12).all()  # the price: more alarms
