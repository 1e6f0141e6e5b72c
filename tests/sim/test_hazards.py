"""Hazard families F1 (moving discs), F2 (glass), F3 (latency and slip), F4 (traps) and
the control C2 (odometry drift): off is today's world; on, the compiled simulator, the
oracle, the Gymnasium env and the lockstep env agree."""

import numpy as np
import pytest

from navfail.checks import ConfigError
from navfail.sim import SimConfig, kernels, simulate, slots
from navfail.sim.env import NavigationEnv
from navfail.sim.slots import RECORD_NAMES
from study.closed_loop.vector_env import VectorNavigation
from tests.oracles import sim_reference as reference
from tests.sim.test_oracle import COLLISION

FAMILIES = {
    "F1": {"crossers": [2, 4]},
    "F2": {"glass_share": 0.25},
    "F3": {"latency_s": [0.0, 0.4], "traction": [0.4, 1.0]},
    "F4": {"traps": 2},
    "F4 pairs": {"traps": 2, "trap_pockets": False},
    "C2": {"odometry_heading_noise": 0.02, "odometry_scale": 0.02},
    "all": {"crossers": [1, 2], "glass_share": 0.5, "traps": 2, "latency_s": [0.1, 0.3],
            "traction": [0.5, 0.9], "odometry_heading_noise": 0.05, "odometry_scale": 0.05},
}


def _cfg(hazards, n=8, **more):
    return SimConfig.from_dict(COLLISION | {"n_episodes": n, "hazards": hazards} | more)


def test_off_is_todays_world():
    """No hazard block, an empty one and the defaults written out are one config: the
    same fingerprint (so caches and published runs stand) and no hazard in the kernel."""
    plain = SimConfig.from_dict({"n_episodes": 5})
    empty = SimConfig.from_dict({"n_episodes": 5, "hazards": {}})
    spelled = SimConfig.from_dict({"n_episodes": 5, "hazards": {
        "crossers": [0, 0], "glass_share": 0.0, "traps": 0}})
    assert plain.fingerprint(0) == empty.fingerprint(0) == spelled.fingerprint(0)
    assert "hazards" not in plain.to_dict()
    g = plain.global_vector()
    switches = [slots.G_CROSSERS_MAX, slots.G_GLASS_SHARE, slots.G_TRAPS, slots.G_DELAY_MAX,
                slots.G_ODO_HEADING, slots.G_ODO_SCALE]
    assert not g[switches].any()
    assert (g[[slots.G_TRACTION_MIN, slots.G_TRACTION_MAX]] == 1).all()
    on = _cfg({"traps": 2})
    assert on.to_dict()["hazards"]["traps"] and on.fingerprint(0) != plain.fingerprint(0)
    a, b = simulate(plain, 0), simulate(SimConfig.from_dict(plain.to_dict()), 0)
    assert all(np.array_equal(x, y)
               for x, y in zip(a.arrays().values(), b.arrays().values(), strict=True))


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_compiled_matches_reference(family):
    cfg = _cfg(FAMILIES[family], n=6)
    ep = simulate(cfg, 2, dtype=np.float64)
    for k in range(cfg.n_episodes):
        ref = reference.run_episode(cfg, 2, k)
        s = ep.episode_slice(k)
        assert s.stop - s.start == len(ref.records["x"]), f"episode {k}: length differs"
        for name in RECORD_NAMES:  # as tests/sim/test_oracle.py: exact early, close late
            got, want = getattr(ep, name)[s], ref.records[name]
            np.testing.assert_allclose(got[:200], want[:200], rtol=0, atol=1e-9,
                                       err_msg=f"{family} episode {k}: {name}")
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-4,
                                       err_msg=f"{family} episode {k}: {name}")
        np.testing.assert_allclose(ep.readings[s], ref.readings, rtol=0, atol=1e-4)
        n = int(ep.n_obstacles[k])
        np.testing.assert_allclose(ep.obstacles[k, :n], ref.obstacles, atol=1e-5)


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_env_and_lockstep_replay_the_batch_episodes(family):
    """The Gymnasium env and the lockstep env under the built-in controller drive the
    batch simulator's episodes bit for bit (moving discs, glass and traps included),
    and the lockstep's kept rollouts give the oracle's answer of fresh ones."""
    cfg = _cfg(FAMILIES[family], n=4)
    ep = simulate(cfg, 3, dtype=np.float64)
    names = cfg.configuration_names
    for k in range(cfg.n_episodes):
        s = ep.episode_slice(k)
        env = NavigationEnv(cfg, configuration=names[ep.configuration[s.start]], seed=3)
        env.reset(options={"episode": k})
        rows, done = [env.state_vector()], False
        while not done:
            _, _, term, trunc, _ = env.step(env.controller_command())
            rows.append(env.state_vector())
            done = term or trunc
        n = s.stop - s.start
        want = np.column_stack([ep.x[s], ep.y[s], ep.theta[s], ep.v[s], ep.omega[s],
                                ep.readings[s], ep.clearance[s]]).astype(np.float32)
        np.testing.assert_array_equal(np.array(rows)[:n], want)
    kept, fresh = VectorNavigation(cfg, 3), VectorNavigation(cfg, 3)
    kept.reset()
    fresh.reset()
    xs = [[] for _ in range(cfg.n_episodes)]
    while kept.active.any():
        for e in np.flatnonzero(kept.active):
            xs[e].append(kept.rows()[e])
        fresh.forget_lookahead()
        np.testing.assert_array_equal(kept.lookahead(20), fresh.lookahead(20))
        kept.step(kept.cmd[:, 0], kept.cmd[:, 1])
        fresh.step(fresh.cmd[:, 0], fresh.cmd[:, 1])
    for k in range(cfg.n_episodes):  # the tick that ends an episode is the batch's last
        s = ep.episode_slice(k)
        want = np.column_stack([ep.x[s], ep.y[s], ep.theta[s], ep.v[s], ep.omega[s],
                                ep.readings[s], ep.clearance[s]]).astype(np.float32)
        assert len(want) - 1 <= len(xs[k]) <= len(want)
        np.testing.assert_array_equal(np.array(xs[k]), want[:len(xs[k])])


def test_glass_returns_only_near_normal_incidence():
    """A glass circle 2 m ahead: a beam through its centre returns, one that grazes it
    at 30 degrees from the normal passes; a 360-degree scan still finds its nearest
    point (normal incidence) where a beam does not."""
    g = _cfg({"glass_share": 1.0}).global_vector()
    obs = np.array([[4.0, 1.0, 1.0, slots.K_GLASS]])
    assert kernels.cast(1.0, 1.0, 1.0, 0.0, obs, 1, g, np.inf) == pytest.approx(2.0)
    a = np.deg2rad(7.0)  # meets the surface about 30 degrees from the normal
    assert kernels.cast(1.0, 1.0, np.cos(a), np.sin(a), obs, 1, g, np.inf) == np.inf
    solid = obs.copy()
    solid[0, slots.O_KIND] = slots.K_SOLID
    assert kernels.cast(1.0, 1.0, np.cos(a), np.sin(a), solid, 1, g, np.inf) < 3.0
    # beams at +-45 degrees miss the glass; the scan's 5-degree rays find it
    readings = np.zeros(2)
    kernels.true_ranges(1.0, 1.0, 0.0, obs, 1, g, np.deg2rad([45.0, -45.0]), readings)
    assert (readings == g[slots.G_MAX_RANGE]).all()
    assert kernels.sensed_clearance(1.0, 1.0, obs, 1, g, 2.0) == pytest.approx(2.0, abs=1e-9)


def test_moving_discs_are_a_pure_function_of_the_tick():
    cfg = _cfg({"crossers": [3, 3]})
    g = cfg.global_vector()
    rows = np.zeros((cfg.obstacle_rows(8), slots.O_SIZE))
    _, n = kernels.build_world(np.uint64(11), np.uint64(5), g, 8, rows)
    assert n == 11 and (rows[8:11, slots.O_KIND] == slots.K_CROSSER + np.arange(3)).all()
    at = {}
    for t in (40, 7, 300, 7, 40):  # any order, any repeat: the same place
        kernels.move_crossers(np.uint64(11), t, g, rows, n)
        at.setdefault(t, rows[8:11].copy())
        np.testing.assert_array_equal(rows[8:11], at[t])
    step = np.linalg.norm(at[40][:, :2] - at[7][:, :2], axis=1) / (33 * cfg.world.dt)
    assert (step <= cfg.hazards.crosser_speed[1] + 1e-9).all()  # no faster than allowed
    assert ((rows[8:11, 2] >= 0.25) & (rows[8:11, 2] <= 0.35)).all()


def test_traps_sit_on_the_start_goal_line():
    cfg = _cfg({"traps": 2, "trap_gap": [0.5, 1.0]}, n=40)
    g = cfg.global_vector()
    for lk in range(40):
        rows = np.zeros((cfg.obstacle_rows(0), slots.O_SIZE))
        _, n = kernels.build_world(np.uint64(1), np.uint64(lk), g, 0, rows)
        c = rows[:n]
        assert n in (4, 13, 22)  # two templates: gap pairs (2) or U pockets (11)
        # every template circle lies within 2 m of the start-goal line (1,1)-(19,19)
        assert (np.abs(c[:, 1] - c[:, 0]) / np.sqrt(2) < 2.0).all()
        if n == 4:  # two gap pairs: the surfaces of each pair 0.5-1.0 m apart
            for a, b in ((0, 1), (2, 3)):
                gap = np.hypot(*(c[a, :2] - c[b, :2])) - c[a, 2] - c[b, 2]
                assert 0.5 - 1e-9 <= gap <= 1.0 + 1e-9


def test_one_trap_is_the_first_of_two():
    two, one = _cfg({"traps": 2}), _cfg({"traps": 1})
    a, b = (np.zeros((c.obstacle_rows(0), slots.O_SIZE)) for c in (two, one))
    kernels.build_world(np.uint64(1), np.uint64(3), two.global_vector(), 0, a)
    _, n1 = kernels.build_world(np.uint64(1), np.uint64(3), one.global_vector(), 0, b)
    assert n1 in (2, 11) and np.array_equal(a[:n1], b[:n1])


@pytest.mark.parametrize(("hazards", "message"), [
    ({"crossers": [3, 1]}, "data.hazards.crossers: must be [low, high]"),
    ({"crosser_speed": [0.0, 1.0]}, "data.hazards.crosser_speed: must be [low, high]"),
    ({"glass_share": 1.5}, "data.hazards.glass_share"),
    ({"gap": 1}, "data.hazards.gap: unknown setting; allowed: clearance_rays"),
    ({"traps": 3}, "data.hazards.traps"),
    ({"latency_s": [0.0, 2.0]}, "data.hazards.latency_s: at most 8 ticks"),
    ({"traction": [0.5, 1.5]}, "data.hazards.traction"),
])
def test_bad_hazards_are_named(hazards, message):
    with pytest.raises(ConfigError, match=message.replace("[", r"\[")):
        SimConfig.from_dict({"hazards": hazards})


def test_latency_delays_commands_and_slip_slows_the_response():
    """F3: with a 0.4 s delay the wheels see the first command 4 ticks later; with
    traction 0.4 the robot reaches cruise speed 2.5 times later."""
    fast = _cfg({}, n=1)
    slow = _cfg({"latency_s": [0.4, 0.4], "traction": [0.4, 0.4]}, n=1)
    a, b = simulate(fast, 0, dtype=np.float64), simulate(slow, 0, dtype=np.float64)
    assert (b.v[:5] == 0).all() and a.v[1] > 0
    assert a.v_cmd[0] == b.v_cmd[0]  # the same first command, applied later
    ticks = [int(np.argmax(ep.v >= 0.5)) for ep in (a, b)]
    assert ticks[1] - 4 == pytest.approx(2.5 * ticks[0], abs=1.5)


def test_odometry_drifts_while_physics_keeps_the_truth():
    """C2: the pose channels drift away from the truth (odometry), while the true
    distances (labels) are those of the same drive without odometry errors."""
    truth = simulate(_cfg({}, n=2), 1, dtype=np.float64)
    drift = simulate(_cfg({"odometry_heading_noise": 0.02, "odometry_scale": 0.02}, n=2), 1,
                     dtype=np.float64)
    np.testing.assert_array_equal(truth.min_distance, drift.min_distance)
    np.testing.assert_array_equal(truth.path_deviation, drift.path_deviation)
    err = np.hypot(truth.x - drift.x, truth.y - drift.y)
    assert err[0] == 0 and err.max() > 0.05
