import numpy as np
import pytest

from navfail.sim import SimConfig, simulate
from navfail.sim.env import NavigationEnv


def test_env_with_builtin_controller_replays_the_batch_episode():
    cfg = SimConfig.from_dict({"n_episodes": 1, "mix": {"drift": 1.0}})
    ep = simulate(cfg, 5, dtype=np.float64)
    env = NavigationEnv(cfg, configuration="drift", seed=5)
    _, info = env.reset()
    xs, costs = [env.x], [info["cost"]]
    done = False
    while not done:
        _obs, _reward, term, trunc, info = env.step(None)
        xs.append(env.x)
        costs.append(info["cost"])
        done = term or trunc
    n = ep.n_steps
    np.testing.assert_allclose(xs[:n], ep.x, atol=1e-12)
    assert len(xs) == n


def test_costs_are_separate_from_reward_and_consistent():
    env = NavigationEnv(SimConfig(), configuration="aggressive", seed=1)
    env.reset()
    for _ in range(200):
        obs, reward, term, trunc, info = env.step(None)
        parts = info["cost_path_deviation"] + info["cost_near_miss"] + info["cost_collision"]
        assert info["cost"] == parts
        assert info["cost"] >= 0 and np.isfinite(reward)
        assert env.observation_space.contains(obs)
        if term or trunc:
            break


def test_user_actions_drive_the_robot_and_are_validated():
    env = NavigationEnv(seed=0)
    env.reset()
    x0 = env.x
    for _ in range(10):
        env.step(np.array([1.0, 0.0]))
    assert env.x > x0
    with pytest.raises(ValueError, match="action"):
        env.step(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="configuration"):
        NavigationEnv(configuration="warp")


def test_gymnasium_checker_and_registration():
    import warnings

    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env

    from navfail.sim.env import ENV_ID, NavigationEnv

    with warnings.catch_warnings():
        # the checker's advice (normalised action box, a finite distance bound) is not a
        # failure: the action is a physical (v, omega) command, the distance unbounded
        warnings.filterwarnings("ignore", message=".*(symmetric and normalized|infinity|"
                                                  "render modes).*")
        check_env(NavigationEnv(seed=0))
    env = gym.make(ENV_ID, seed=3)
    obs, _ = env.reset(seed=5)
    ref, _ = NavigationEnv(seed=3).reset(seed=5)
    np.testing.assert_array_equal(obs, ref)
    obs2, *_ = env.step(None)
    assert obs2.shape == ref.shape
