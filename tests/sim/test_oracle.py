"""The compiled simulator against the plain-NumPy reference, episode by episode."""

import numpy as np
import pytest

from navfail.sim import SimConfig, reference, simulate
from navfail.sim.layout import RECORD_NAMES

COLLISION = {
    "n_episodes": 16, "terminate_on_contact": True,
    "controller": {"bounded": True, "repulsion_cap": 0.5, "k_tangential": 0.5,
                   "stop_dist": 0.0, "slow_dist": 0.5},
    "scenarios": {"nominal": {"drift_rate": 0.02},
                  "degraded": {"repulsion_scale": 0.5, "speed_scale": 1.6,
                               "extra_obstacles": 6}},
    "mix": {"nominal": 0.5, "degraded": 0.5},
}


@pytest.mark.parametrize(("over", "seed"), [({"n_episodes": 12}, 3), (COLLISION, 1)])
def test_compiled_matches_reference(over, seed):
    cfg = SimConfig.from_dict(over)
    ep = simulate(cfg, seed, dtype=np.float64)
    seen = set()
    for k in range(cfg.n_episodes):
        ref = reference.run_episode(cfg, seed, k)
        s = ep.episode_slice(k)
        assert s.stop - s.start == len(ref.records["x"]), f"episode {k}: length differs"
        for name in RECORD_NAMES:
            # 1e-8: the two sum forces in a different order; over 500 steps of
            # feedback the float64 rounding difference grows to about 1e-9, and a
            # grazing ray (ray-circle root near zero) amplifies it relative to the range
            np.testing.assert_allclose(getattr(ep, name)[s], ref.records[name], rtol=1e-8,
                                       atol=1e-8, err_msg=f"episode {k}: {name}")
        np.testing.assert_allclose(ep.readings[s], ref.readings, rtol=1e-8, atol=1e-8)
        n = int(ep.n_obstacles[k])
        np.testing.assert_allclose(ep.obstacles[k, :n], ref.obstacles, atol=1e-12)
        seen.add(ep.configuration_names[ep.configuration[s.start]])
    assert seen == set(cfg.configuration_names)  # every configuration was exercised
