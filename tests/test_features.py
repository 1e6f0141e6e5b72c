import numpy as np
import pytest
import torch

from navfail.data.simulated import label_episodes
from navfail.features import (
    FEATURE_NAMES,
    RANGE_FEATURES,
    FeatureExtractor,
    add_range_feature_noise,
    extract_features,
    features_one_window,
)
from navfail.sim import SimConfig, simulate
from navfail.windows import make_windows


@pytest.fixture(scope="module")
def windows():
    cfg = SimConfig.from_dict({"n_episodes": 24})
    ep = simulate(cfg, 4)
    return make_windows(ep, label_episodes(ep, cfg))


def test_there_are_21_named_features():
    assert len(FEATURE_NAMES) == 21 == len(set(FEATURE_NAMES))


def test_torch_features_match_per_window_numpy_loop(windows):
    idx = np.random.default_rng(0).choice(len(windows), 300, replace=False)
    got = extract_features(windows.raw[idx], chunk=64)
    ref = np.stack([features_one_window(w) for w in windows.raw[idx]])
    np.testing.assert_allclose(got, ref, rtol=1e-4, atol=1e-4)


def test_scripted_equals_eager(windows):
    fx = FeatureExtractor()
    from navfail.monitor.module import script

    scripted = script(fx)
    x = torch.from_numpy(windows.raw[:500])
    torch.testing.assert_close(scripted(x), fx(x), rtol=0, atol=0)


def test_noise_feature_estimates_sigma_from_readings():
    rng = np.random.default_rng(0)
    for sigma in (0.05, 0.15):
        raw = np.zeros((400, 10, 10), dtype=np.float32)
        raw[:, :, 3] = 0.5
        # a robot approaching obstacles: smooth ranges plus white noise
        trend = np.linspace(3.0, 2.0, 10)[None, :, None]
        raw[:, :, 5:] = trend + rng.normal(0, sigma, (400, 10, 5))
        est = np.median(extract_features(raw)[:, FEATURE_NAMES.index("sensor_noise")])
        assert est == pytest.approx(sigma, rel=0.25)


def test_noise_feature_ignores_dropouts():
    raw = np.zeros((1, 10, 10), dtype=np.float32)
    raw[0, :, 5:] = 2.0
    raw[0, ::2, 5] = 5.0  # dropped-out sensor returns max range
    assert extract_features(raw)[0, -1] == 0.0


def test_range_feature_noise_only_touches_range_features(windows):
    f = extract_features(windows.raw[:200])
    g = add_range_feature_noise(f, 0.1, seed=1)
    changed = np.where(np.any(f != g, axis=0))[0]
    assert tuple(changed) == RANGE_FEATURES
    assert np.std(g[:, RANGE_FEATURES] - f[:, RANGE_FEATURES]) == pytest.approx(0.1, rel=0.1)
    np.testing.assert_array_equal(g, add_range_feature_noise(f, 0.1, seed=1))
    np.testing.assert_array_equal(add_range_feature_noise(f, 0.0, seed=1), f)
    with pytest.raises(ValueError, match="feature_noise_sigma"):
        add_range_feature_noise(f, -1.0, seed=1)


def test_bad_raw_shape():
    with pytest.raises(ValueError, match="raw"):
        extract_features(np.zeros((3, 10, 4)))


def test_sensor_layout_follows_the_config():
    from navfail.data.simulated import build_sim_table

    cfg = SimConfig.from_dict({"n_episodes": 6, "sensing": "sensed", "sensors": {
        "angles_deg": [-90, -60, -30, 0, 30, 60, 90]}})
    t = build_sim_table(simulate(cfg, 0), cfg, n_normal=None)
    assert t.raw.shape[2] == 5 + 7
    front = FEATURE_NAMES.index("front_range")
    np.testing.assert_allclose(t.features[:, front], t.raw[:, -1, 5 + 3], atol=0.5)


def test_the_named_columns_match_what_forward_reads():
    """``forward`` reads stage 1's goal offsets, heading, displacement and goal sums at
    fixed offsets; they must be the positions of those names in STAGE1."""
    from navfail.features import STAGE1, TAIL

    assert STAGE1.index("goal_dx_first") == 4 and STAGE1.index("goal_dy_last") == 7
    assert STAGE1.index("heading_last") == 8 and STAGE1.index("disp_x") == 10
    assert STAGE1.index("goal_sum_x") == 12 and len(STAGE1) == 14
    assert TAIL.index("noise") == 11 and TAIL[-1] == "goal_progress"


def test_features_are_placed_by_name():
    """Every feature names one intermediate column, and the offsets ``forward`` reads by
    position are those names' positions in STAGE1."""
    from navfail.features import FEATURE_NAMES, FEATURE_SOURCES, STAGE1, STAGE2, TAIL

    assert list(FEATURE_SOURCES) == list(FEATURE_NAMES)
    assert set(FEATURE_SOURCES.values()) <= set(STAGE1) | set(STAGE2) | set(TAIL)
    assert [STAGE1.index(n) for n in ("goal_dx_first", "goal_dy_first", "goal_dx_last",
                                      "goal_dy_last", "heading_last", "disp_x",
                                      "goal_sum_x")] == [4, 5, 6, 7, 8, 10, 12]


def test_features_are_the_same_bytes_at_any_thread_count():
    """Each chunk on one thread, chunks side by side: the thread count changes nothing,
    and the torch thread count is restored afterwards."""
    import torch

    from navfail.data.simulated import feature_extractor_for, sim_windows
    from navfail.features import extract_features
    from navfail.sim import SimConfig, simulate

    cfg = SimConfig.from_dict({"n_episodes": 30})
    raw = sim_windows(simulate(cfg, 2), cfg, 10, 3, 50).raw
    fx = feature_extractor_for(cfg, 10)
    before = torch.get_num_threads()
    out = {}
    try:
        for n in (1, 2, 3):
            torch.set_num_threads(n)
            out[n] = extract_features(raw, fx, chunk=1000)
            assert torch.get_num_threads() == n
    finally:
        torch.set_num_threads(before)
    assert out[1].tobytes() == out[2].tobytes() == out[3].tobytes()
