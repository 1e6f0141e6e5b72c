"""The guarantees as deployed: the realised risk a deployment measures, and the rules
that judge CRC and Learn-then-Test on it."""

from __future__ import annotations

import numpy as np
import pytest

from navfail.calibration import realized_risk as episode_risk
from navfail.labels import CostLevels
from study.analyses.verdicts import claim_deployed_crc, claim_deployed_ltt


def test_the_realised_risk_is_the_mean_over_episodes_of_each_ones_missed_cost_share():
    rng = np.random.default_rng(0)
    n = 400
    g = rng.integers(0, 30, n)
    c = rng.choice([0.0, 1.0, 5.0, 25.0], n)
    p = rng.random(n)
    for thr in (0.0, 0.3, 0.7, np.inf):
        per = [(c[g == e] * (p[g == e] < thr)).sum() / (25.0 * (g == e).sum())
               for e in np.unique(g)]
        assert episode_risk(p, c, g, thr, "missed_cost", CostLevels()) == \
            pytest.approx(np.mean(per))
    # only near-misses and collisions count for the high-severity loss
    high = [(np.where(c[g == e] >= 5, c[g == e], 0) * (p[g == e] < 0.5)).sum()
            / (25.0 * (g == e).sum()) for e in np.unique(g)]
    assert episode_risk(p, c, g, 0.5, "missed_high_severity", CostLevels()) == \
        pytest.approx(np.mean(high))


def _record(method, risk, se, exceed, alpha=0.02, on="windows"):
    return {"weighting": "fixed", "method": method, "alpha": alpha, "calibrated_on": on,
            "deployments": 25, "risk_windows_mean": risk, "risk_ticks_mean": risk,
            "risk_ticks_se": se, "exceed_windows": exceed, "exceed_ticks": exceed,
            "risk_no_alert_ticks": 0.011}


def _facts(*recs):
    return {"deployment": {"facts": {"model": "lr", "delta": 0.1, "records": list(recs)}}}


@pytest.mark.parametrize(("risk", "status"), [
    (0.018, "holds"), (0.021, "holds partly"), (0.03, "does not hold")])
def test_crc_as_deployed_is_judged_by_its_mean_per_tick_risk(risk, status):
    # the tick-calibrated row never decides: the rule judges train.py's path
    v = claim_deployed_crc(_facts(_record("crc", risk, 0.001, 0.3),
                                  _record("crc", 0.5, 0.001, 1.0, on="ticks")))
    assert v["status"] == status


@pytest.mark.parametrize(("exceed", "status"), [
    (0.08, "holds"), (0.12, "holds partly"), (0.2, "does not hold")])
def test_ltt_as_deployed_is_judged_by_its_share_of_exceeding_deployments(exceed, status):
    v = claim_deployed_ltt(_facts(_record("ltt", 0.01, 0.001, exceed),
                                  _record("crc", 0.5, 0.001, 1.0)))
    assert v["status"] == status
    assert claim_deployed_ltt({}) is None and claim_deployed_crc(_facts()) is None
