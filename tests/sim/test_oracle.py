"""The compiled simulator against the plain-NumPy reference, episode by episode."""

import numpy as np
import pytest

from navfail.sim import SimConfig, simulate
from navfail.sim.slots import RECORD_NAMES
from tests.oracles import sim_reference as reference

COLLISION = {
    "n_episodes": 16, "terminate_on_contact": True,
    "controller": {"bounded": True, "repulsion_cap": 0.5, "k_tangential": 0.5,
                   "stop_dist": 0.0, "slow_dist": 0.5},
    "scenarios": {"nominal": {"drift_rate": 0.02},
                  "degraded": {"repulsion_scale": 0.5, "speed_scale": 1.6,
                               "extra_obstacles": 6}},
    "mix": {"nominal": 0.5, "degraded": 0.5},
}


WALLS_SENSED = {"n_episodes": 8, "layouts": "fixed", "sensing": "sensed",
                "world": {"walls": True}}
PER_EPISODE = {"n_episodes": 10, "layouts": "per_episode"}


@pytest.mark.parametrize(("over", "seed"), [({"n_episodes": 12}, 3), (COLLISION, 1),
                                            (WALLS_SENSED, 2), (PER_EPISODE, 4)])
def test_compiled_matches_reference(over, seed):
    cfg = SimConfig.from_dict(over)
    ep = simulate(cfg, seed, dtype=np.float64)
    seen = set()
    for k in range(cfg.n_episodes):
        ref = reference.run_episode(cfg, seed, k)
        s = ep.episode_slice(k)
        assert s.stop - s.start == len(ref.records["x"]), f"episode {k}: length differs"
        # The two implementations sum forces in a different order. Over an episode the
        # closed loop amplifies that rounding: in episode 0 of PER_EPISODE a 1e-13
        # difference at step 217 grows to 1.6e-5 (omega) by step 500. So the first 200
        # steps must agree to 1e-9, the rest to 1e-4; a logic error shows as centimetres.
        for name in RECORD_NAMES:
            got, want = getattr(ep, name)[s], ref.records[name]
            np.testing.assert_allclose(got[:200], want[:200], rtol=0, atol=1e-9,
                                       err_msg=f"episode {k}: {name}")
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-4,
                                       err_msg=f"episode {k}: {name}")
        np.testing.assert_allclose(ep.readings[s][:200], ref.readings[:200], rtol=0,
                                   atol=1e-9)
        np.testing.assert_allclose(ep.readings[s], ref.readings, rtol=0, atol=1e-4)
        n = int(ep.n_obstacles[k])
        np.testing.assert_allclose(ep.obstacles[k, :n], ref.obstacles, atol=1e-12)
        seen.add(ep.configuration_names[ep.configuration[s.start]])
    assert seen == set(cfg.configuration_names)  # every configuration was exercised
