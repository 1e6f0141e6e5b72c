"""Obstacle layouts, the clearance channel and the two sensing modes."""

import numpy as np
import pytest

from navfail.data.simulated import build_sim_table, event_lengths, label_episodes, summarize
from navfail.data.splits import fold_indices
from navfail.sim import SimConfig, simulate
from navfail.sim.env import NavigationEnv


def _maps(ep) -> dict[int, np.ndarray]:
    """Obstacles of each layout id; asserts that episodes sharing an id share the map."""
    out: dict[int, np.ndarray] = {}
    for k in range(ep.n_episodes):
        n = int(ep.n_obstacles[k])
        obs = ep.obstacles[k, :n]
        lid = int(ep.layout[k])
        if lid in out:
            np.testing.assert_array_equal(out[lid], obs, err_msg=f"layout {lid}")
        out[lid] = obs
    return out


def test_shared_layouts_are_balanced_and_shared():
    cfg = SimConfig.from_dict({"n_episodes": 40, "layouts": "shared", "n_layouts": 4})
    ep = simulate(cfg, 0)
    assert sorted(np.bincount(ep.layout).tolist()) == [10, 10, 10, 10]
    maps = _maps(ep)
    assert len(maps) == 4
    assert len({m.tobytes() for m in maps.values()}) == 4  # four different maps


def test_fixed_and_per_episode_layouts():
    fixed = simulate(SimConfig.from_dict({"n_episodes": 6, "layouts": "fixed"}), 0)
    assert set(fixed.layout.tolist()) == {0}
    assert len(_maps(fixed)) == 1
    per = simulate(SimConfig.from_dict({"n_episodes": 6, "layouts": "per_episode"}), 0)
    np.testing.assert_array_equal(per.layout, np.arange(6))
    assert len({per.obstacles[k].tobytes() for k in range(6)}) == 6


def test_maps_depend_on_the_layout_seed_only():
    base = {"n_episodes": 12, "layouts": "shared", "n_layouts": 3}
    a = _maps(simulate(SimConfig.from_dict(base), seed=0))
    b = _maps(simulate(SimConfig.from_dict(base), seed=7))  # other episodes, same maps
    c = _maps(simulate(SimConfig.from_dict({**base, "layout_seed": 1}), seed=0))
    for k in range(3):
        np.testing.assert_array_equal(a[k], b[k])
    assert all(a[k].tobytes() != c[k].tobytes() for k in range(3))


def test_layout_bytes_are_deterministic_in_chunks():
    cfg = SimConfig.from_dict({"n_episodes": 10, "layouts": "shared", "n_layouts": 3})
    whole = simulate(cfg, 2)
    part = simulate(cfg, 2, episode_ids=np.arange(5, 10))
    np.testing.assert_array_equal(whole.layout[5:], part.layout)
    np.testing.assert_array_equal(whole.x[whole.offsets[5]:], part.x)


@pytest.mark.parametrize(("field", "value", "match"), [
    ("layouts", "many", "data.layouts: unknown 'many'; allowed: per_episode, shared, fixed"),
    ("n_layouts", 0, "data.n_layouts: must be an integer >= 1"),
    ("layout_seed", -1, "data.layout_seed"),
    ("sensing", "lidar", "data.sensing: unknown 'lidar'; allowed: paper, sensed"),
    ("protocol", "bogus", "data.protocol: unknown 'bogus'; allowed: group_kfold, layout_kfold"),
])
def test_bad_layout_and_sensing_settings(field, value, match):
    with pytest.raises(ValueError, match=match):
        SimConfig.from_dict({field: value})


def test_clearance_channel_noise_follows_the_configuration():
    cfg = SimConfig.from_dict({"n_episodes": 20, "mix": {"normal": 0.5, "noisy": 0.5}})
    ep = simulate(cfg, 0, dtype=np.float64)
    inside = (ep.min_distance > 0.5) & (ep.min_distance < cfg.sensors.max_range - 0.5)
    err = ep.clearance - ep.min_distance
    for name, sigma in (("normal", 0.1), ("noisy", 0.15)):  # max(clearance_sigma, sigma)
        rows = inside & (ep.configuration == ep.configuration_names.index(name))
        assert abs(err[rows].mean()) < 0.01
        assert err[rows].std() == pytest.approx(sigma, rel=0.05)
    assert ep.clearance.min() >= 0 and ep.clearance.max() <= cfg.sensors.max_range


def test_sensed_labels_see_only_what_the_beams_see():
    paper = SimConfig.from_dict({"n_episodes": 30})
    sensed = SimConfig.from_dict({"n_episodes": 30, "sensing": "sensed"})
    ep = simulate(paper, 0)
    lp, ls = label_episodes(ep, paper), label_episodes(ep, sensed)
    # a beam distance is never below the true clearance, so sensed near-misses are a subset
    cap = np.minimum(ep.min_distance, paper.sensors.max_range)
    assert (ep.visible_distance >= cap - 1e-5).all()
    assert ((ls == 2) <= (lp >= 2)).all()
    assert (ls == 2).sum() < (lp == 2).sum()
    np.testing.assert_array_equal(ls == 3, lp == 3)  # contact is physical in both modes


@pytest.mark.parametrize(("sensing", "channels"), [("paper", 11), ("sensed", 10)])
def test_sensing_modes_through_table_env_and_features(sensing, channels):
    cfg = SimConfig.from_dict({"n_episodes": 8, "sensing": sensing})
    ep = simulate(cfg, 0)
    t = build_sim_table(ep, cfg, n_normal=None)
    assert t.raw.shape[2] == channels == len(t.info["channels"])
    minr = t.features[:, t.feature_names.index("min_range_current")]
    expect = t.raw[:, -1, 10] if sensing == "paper" else t.raw[:, -1, 5:10].min(axis=1)
    np.testing.assert_allclose(minr, expect, atol=1e-5)
    env = NavigationEnv(cfg, configuration=ep.configuration_names[ep.configuration[0]])
    env.reset(options={"episode": 0})
    row = env.state_vector()
    assert row.shape == (channels,)
    assert t.order[0] == 9  # the first window ends at step 9 of episode 0
    np.testing.assert_allclose(row, t.raw[0, 0], atol=1e-5)  # the env's step 0 is its row 0
    # the whole episode: every row and every label of the batch simulator
    s = ep.episode_slice(0)
    steps = np.concatenate([np.stack([ep.x, ep.y, ep.theta, ep.v, ep.omega], 1), ep.readings,
                            *([ep.clearance[:, None]] if sensing == "paper" else [])], 1)[s]
    levels = label_episodes(ep, cfg)[s]
    rows, sev = [row], [env._info()["severity"]]
    while True:
        _, _, term, trunc, info = env.step(env.controller_command())
        rows.append(env.state_vector())
        sev.append(info["severity"])
        if term or trunc:
            break
    assert len(rows) == s.stop - s.start
    np.testing.assert_allclose(np.array(rows), steps, atol=1e-4)
    assert sev == levels.tolist()


def test_layout_kfold_never_tests_on_a_training_map():
    cfg = SimConfig.from_dict({"n_episodes": 60, "layouts": "shared", "n_layouts": 10})
    t = build_sim_table(simulate(cfg, 0), cfg, n_normal=None, protocol="layout_kfold")
    for k in range(5):
        f = fold_indices(t, k, cal_fraction=0.2, val_fraction=0.15)
        train = np.concatenate([f.fit, f.val, f.calibration])
        assert not set(t.layout[train]) & set(t.layout[f.test])
        assert not set(t.layout[f.fit]) & set(t.layout[f.calibration])


def test_event_statistics_in_the_summary():
    cfg = SimConfig.from_dict({"n_episodes": 40})
    ep = simulate(cfg, 0)
    s = summarize(ep, cfg)
    lengths = event_lengths(label_episodes(ep, cfg), ep.offsets)
    ev = s["near_miss_events"]
    assert ev["events"] == len(lengths) and ev["mean_steps"] == pytest.approx(lengths.mean())
    assert s["layouts"] == {"mode": "shared", "distinct": len(np.unique(ep.layout)),
                            "layout_seed": 0}


@pytest.mark.parametrize("sensing", ["paper", "sensed"])
def test_both_sensing_modes_run_through_the_scripted_monitor(sensing):
    import torch

    from navfail.data.simulated import feature_extractor_for
    from navfail.features import extract_features
    from navfail.monitor.module import Monitor, script

    cfg = SimConfig.from_dict({"n_episodes": 6, "sensing": sensing})
    t = build_sim_table(simulate(cfg, 0), cfg, n_normal=None)
    fx = feature_extractor_for(cfg)
    torch.manual_seed(0)
    net = torch.nn.Linear(21, 1)
    mean, std = t.features.mean(0), t.features.std(0) + 1e-3
    raw_c = t.raw.shape[2]
    m = script(Monitor(fx, net, False, torch.tensor(mean), torch.tensor(std),
                                 torch.zeros(raw_c), torch.ones(raw_c), 0.5, 10, "{}"))
    p, _ = m(torch.from_numpy(t.raw[:64]))
    with torch.no_grad():
        ref = torch.sigmoid(net(torch.from_numpy((extract_features(t.raw[:64], fx) - mean)
                                                 / std))).reshape(-1)
    assert torch.allclose(p.reshape(-1), ref, atol=1e-5)
    with pytest.raises(Exception, match=f"expected {raw_c} channels"):
        m(torch.from_numpy(t.raw[:4, :, :9]))
