import json
import subprocess

import pytest

from navfail.sim import SimConfig
from tests.conftest import ROOT, script_in_process


@pytest.mark.parametrize(
    ("over", "field"),
    [
        ({"n_episodes": -5}, "data.n_episodes"),
        ({"n_episodes": 0}, "data.n_episodes"),
        ({"n_episodes": 2.5}, "data.n_episodes"),
        ({"mix": {"normal": 0.5, "noisy": 0.1}}, "data.mix: shares must sum to 1"),
        ({"mix": {"normal": 0.9, "warp_drive": 0.1}}, "data.mix.warp_drive: unknown configuration"),
        ({"mix": {"normal": 1.5, "noisy": -0.5}}, "data.mix.noisy"),
        ({"scenarios": {"normal": {"dropout": 1.5}}}, "data.scenarios.normal.dropout"),
        ({"scenarios": {"normal": {"sigma": -0.1}}}, "data.scenarios.normal.sigma"),
        ({"scenarios": {"normal": {"colour": 1}}}, "data.scenarios.normal.colour"),
        ({"world": {"radius_min": 2.0, "radius_max": 1.0}}, "data.world.radius_min"),
        ({"world": {"dt": 0}}, "data.world.dt"),
        ({"world": {"goal": [30, 1]}}, "data.world.goal"),
        ({"labels": {"cost_ratio": [5, 1, 25]}}, "data.labels.cost_ratio"),
        ({"controller": {"k_rep": "strong"}}, "data.controller.k_rep"),
        ({"robot": {"v_max": float("nan")}}, "data.robot.v_max"),
        ({"bogus": 1}, "data.bogus: unknown setting"),
    ],
)
def test_bad_config_names_the_field(over, field):
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        SimConfig.from_dict(over)


def test_unknown_configuration_error_lists_allowed_names():
    with pytest.raises(ValueError) as e:
        SimConfig.from_dict({"mix": {"nominal": 1.0}})
    for name in ("normal", "noisy", "drift", "aggressive", "dropout", "drift_noisy"):
        assert name in str(e.value)


def test_mix_counts_are_exact():
    cfg = SimConfig.from_dict({"n_episodes": 2000})
    ids = cfg.assign_configurations(0)
    counts = {n: int((ids == i).sum()) for i, n in enumerate(cfg.configuration_names)}
    assert counts == {"normal": 800, "noisy": 200, "drift": 300, "aggressive": 300,
                      "dropout": 200, "drift_noisy": 200}


def _run(args, env, python):
    return subprocess.run([python, str(ROOT / "scripts" / "simulate.py"), *args],
                          capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)


@pytest.mark.parametrize(
    ("override", "field"),
    [
        ("data.n_episodes=-3", "data.n_episodes"),
        ("+data.mix.warp=0.1", "data.mix.warp: unknown configuration"),
        ("data.mix.normal=0.9", "data.mix: shares must sum to 1"),
        ("seed=-1", "seed"),
    ],
)
def test_script_rejects_bad_override_before_work(override, field, tmp_path, capsys,
                                                 monkeypatch):
    code, _, err = script_in_process(
        "simulate", [override, f"hydra.run.dir={tmp_path}/run"], capsys, monkeypatch,
        {"NAVFAIL_CACHE_DIR": str(tmp_path / "cache"), "NAVFAIL_ROOT": str(ROOT)})
    assert code == 2, err
    assert field in err and "Traceback" not in err
    assert not (tmp_path / "cache").exists()  # nothing simulated
    assert not (tmp_path / "run" / "summary.json").exists()


@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_script_writes_summary(tmp_path, script_env, python, capsys, monkeypatch):
    r = _run(["data.n_episodes=30", "seed=3", f"hydra.run.dir={tmp_path}/run"],
             script_env, python)
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert s["episodes"] == 30 and s["seed"] == 3 and s["from_cache"] is False
    assert set(s["shares"]) == {"normal", "path_deviation", "near_miss", "collision"}
    assert sum(s["shares"].values()) == pytest.approx(1.0)
    for k in ("timesteps", "episodes_in_contact", "mean_episode_length", "wall_time_s"):
        assert k in s
    assert "timesteps" in r.stdout
    # the paper's figures are for 2,000 episodes, not 30: no paper column in the header
    assert "paper" not in r.stdout.splitlines()[1]
    code, _, err = script_in_process(  # the second run, in this process, reads the cache
        "simulate", ["data.n_episodes=30", "seed=3", f"hydra.run.dir={tmp_path}/run2"],
        capsys, monkeypatch, script_env)
    assert code == 0, err
    assert json.loads((tmp_path / "run2" / "summary.json").read_text())["from_cache"] is True


def test_script_collision_variant(tmp_path, capsys, monkeypatch):
    code, _, err = script_in_process(
        "simulate", ["data=sim_collision", "data.n_episodes=40",
                     f"hydra.run.dir={tmp_path}/run"], capsys, monkeypatch,
        {"NAVFAIL_CACHE_DIR": str(tmp_path / "cache"), "NAVFAIL_ROOT": str(ROOT)})
    assert code == 0, err
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert s["name"] == "sim_collision" and s["episodes"] == 40


def test_start_equal_to_goal_is_a_config_error():
    with pytest.raises(ValueError, match=r"data\.world\.goal: must be more than goal_tolerance"):
        SimConfig.from_dict({"world": {"goal": [1.0, 1.0]}})


def test_summary_shows_the_paper_column_only_at_the_papers_size():
    from navfail.report.text import format_dataset_summary

    s = {"name": "sim", "seed": 0, "episodes": 2000, "timesteps": 10,
         "shares": {"normal": 1.0, "path_deviation": 0.0, "near_miss": 0.0, "collision": 0.0},
         "episodes_in_contact": 0, "episodes_reaching_goal": 0, "mean_episode_length": 5.0}
    assert "paper" in format_dataset_summary(s) and "1,000,000" in format_dataset_summary(s)
    assert "paper" not in format_dataset_summary(s | {"episodes": 30})


def test_obstacles_that_cannot_be_placed_are_an_error():
    from navfail.sim import simulate

    cfg = SimConfig.from_dict({"n_episodes": 2, "world": {"keepout": 20.0}})
    with pytest.raises(ValueError, match=r"data\.world\.n_obstacles: only 0 of 8 obstacles fit"):
        simulate(cfg, 0)


def test_window_longer_than_every_episode_is_an_error():
    from navfail.data.simulated import build_sim_table
    from navfail.sim import simulate

    cfg = SimConfig.from_dict({"n_episodes": 2, "world": {"max_steps": 5}})
    with pytest.raises(ValueError, match=r"data\.windows\.window: no episode has 10 steps"):
        build_sim_table(simulate(cfg, 0), cfg)


def test_simconfig_defaults_equal_the_primary_yaml():
    """configs/data/sim.yaml and SimConfig() describe the same dataset (one source of
    truth for the simulator's defaults, pinned)."""
    from navfail.cli import data_config
    from tests.conftest import ROOT

    d = data_config("sim", ROOT / "configs")
    for k in ("windows", "cache", "kind", "protocol"):
        d.pop(k, None)
    assert SimConfig.from_dict(d).to_dict() == SimConfig().to_dict()
