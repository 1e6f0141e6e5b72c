import numpy as np
import pytest

from navfail import labels
from navfail.data.simulated import label_episodes
from navfail.sim import SimConfig, simulate
from navfail.windows import (
    fit_uncertainty_range,
    make_windows,
    scale_uncertainty,
    subsample_normals,
)


@pytest.fixture(scope="module")
def data():
    cfg = SimConfig.from_dict({"n_episodes": 30, "mix": {"aggressive": 0.5, "drift": 0.5}})
    ep = simulate(cfg, 2)
    return cfg, ep, label_episodes(ep, cfg)


def test_targets_costs_and_context_against_brute_force(data):
    _, ep, lv = data
    ws = make_windows(ep, lv, window=10, stride=3, horizon=50)
    i = 0
    for k in range(ep.n_episodes):
        s = ep.episode_slice(k)
        for t in range(s.start + 9, s.stop, 3):
            ahead = lv[t:min(t + 51, s.stop)].max()
            assert ws.end_row[i] == t and ws.episode[i] == k
            assert ws.target[i] == (ahead > 0)
            assert ws.cost[i] == labels.cost_of(np.array([ahead]))[0]
            np.testing.assert_array_equal(ws.raw[i, :, 0], ep.x[t - 9:t + 1])
            np.testing.assert_array_equal(ws.raw[i, :, 5:], ep.readings[t - 9:t + 1])
            r = ep.readings[t].astype(np.float64)
            assert ws.P[i] == pytest.approx(1 - min(r.min(), 5.0) / 5.0, abs=1e-6)
            assert ws.U_raw[i] == pytest.approx(r.std(), abs=1e-6)
            assert ws.V[i] == pytest.approx(min(max(ep.v[t] / 1.5, 0), 1), abs=1e-6)
            i += 1
    assert i == len(ws)
    assert ws.target.any() and not ws.target.all()


def test_windows_never_cross_episodes(data):
    _, ep, lv = data
    ws = make_windows(ep, lv, window=25, stride=7, horizon=100)
    first = ws.end_row - 24
    assert np.all(ep.episode[first] == ws.episode)


def test_bad_window_arguments(data):
    _, ep, lv = data
    with pytest.raises(ValueError, match="window"):
        make_windows(ep, lv, window=0)
    with pytest.raises(ValueError, match="horizon"):
        make_windows(ep, lv, horizon=-1)
    with pytest.raises(ValueError, match="levels"):
        make_windows(ep, lv[:-1])


def test_subsampling_keeps_failures_and_is_episode_aware(data):
    _, ep, lv = data
    ws = make_windows(ep, lv)
    n_normal = int((ws.target == 0).sum() // 3)
    keep = subsample_normals(ws, n_normal, seed=0)
    sub = ws.subset(keep)
    assert (sub.target == 0).sum() == n_normal
    assert (sub.target == 1).sum() == (ws.target == 1).sum()
    np.testing.assert_array_equal(keep, subsample_normals(ws, n_normal, seed=0))
    assert not np.array_equal(keep, subsample_normals(ws, n_normal, seed=1))
    # proportional: every episode keeps about a third of its normal windows
    for k in np.unique(ws.episode[ws.target == 0]):
        have = ((ws.episode == k) & (ws.target == 0)).sum()
        kept = ((sub.episode == k) & (sub.target == 0)).sum()
        assert abs(kept - have / 3) <= 1.0
    assert len(subsample_normals(ws, None, 0)) == len(ws)


def test_uncertainty_scaling_uses_given_range():
    u = np.array([0.0, 1.0, 2.0, 4.0], dtype=np.float32)
    lo, hi = fit_uncertainty_range(u[:3])
    np.testing.assert_allclose(scale_uncertainty(u, (lo, hi)), [0.0, 0.5, 1.0, 1.0])
    with pytest.raises(ValueError, match="u_raw"):
        fit_uncertainty_range(np.zeros(0))
