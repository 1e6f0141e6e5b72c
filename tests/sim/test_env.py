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
        _obs, _reward, term, trunc, info = env.step(env.controller_command())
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
        obs, reward, term, trunc, info = env.step(env.controller_command())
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
        warnings.filterwarnings("ignore", message=".*(symmetric and normalized|infinity).*")
        # made through the registry, so the checker also renders every render mode
        check_env(gym.make(ENV_ID, seed=0).unwrapped)
    env = gym.make(ENV_ID, seed=3)
    obs, _ = env.reset(seed=5)
    ref, _ = NavigationEnv(seed=3).reset(seed=5)
    np.testing.assert_array_equal(obs, ref)
    obs2, *_ = env.step(env.unwrapped.controller_command())
    assert obs2.shape == ref.shape
    # the registered time limit is the env's own: the same step truncates under both
    assert env.spec.max_episode_steps == SimConfig().world.max_steps - 1
    env.reset(seed=0)
    n, truncated, terminated = 0, False, False
    while not (truncated or terminated):
        *_, terminated, truncated, _ = env.step(np.zeros(2, np.float32))  # standing still
        n += 1
    assert truncated and not terminated and n == env.spec.max_episode_steps
    assert env.unwrapped.t == n  # the env's own limit, not only the wrapper's


def test_autopilot_render_and_a_make_with_no_prior_import(tmp_path):
    """The Autopilot wrapper drives with the built-in controller (the batch episode,
    exactly); ``rgb_array`` renders the arena; a module-qualified id makes the env in an
    interpreter that never imported navfail; a None action is refused by name."""
    import subprocess
    import sys

    from navfail.checks import ConfigError
    from navfail.sim.env import Autopilot

    cfg = SimConfig.from_dict({"n_episodes": 1, "mix": {"drift": 1.0}})
    ep = simulate(cfg, 5, dtype=np.float64)
    env = Autopilot(NavigationEnv(cfg, configuration="drift", seed=5, render_mode="rgb_array"))
    env.reset()
    xs, done = [env.unwrapped.x], False
    while not done:
        _, _, term, trunc, _ = env.step()
        xs.append(env.unwrapped.x)
        done = term or trunc
    np.testing.assert_allclose(xs, ep.x, atol=1e-12)
    img = env.render()
    assert img.shape == (400, 400, 3) and img.dtype == np.uint8
    robot = (img == np.array([30, 60, 220], np.uint8)).all(axis=2)
    assert robot.any() and robot.sum() < 400  # the robot's disc where the episode ended
    ii, jj = np.nonzero(robot)
    u = env.unwrapped
    assert abs(jj.mean() - 20 * u.x) < 3 and abs(ii.mean() - 20 * (20 - u.y)) < 3  # y up
    assert NavigationEnv(seed=0).render() is None
    with pytest.raises(ConfigError, match="render_mode: unknown 'human'"):
        NavigationEnv(render_mode="human")
    bare = NavigationEnv(seed=0)
    bare.reset()
    with pytest.raises(ConfigError, match=r"action: must be two finite numbers.*Autopilot"):
        bare.step(None)
    code = ("import sys, gymnasium as gym\n"
            "env = gym.make('navfail.sim.env:navfail/Navigation-v0', seed=1)\n"
            "obs, _ = env.reset()\n"
            "print(obs.shape, 'navfail.sim.env' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=120, cwd=tmp_path)
    assert r.returncode == 0 and r.stdout.strip() == "(9,) True", r.stderr
