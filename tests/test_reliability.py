"""Nothing lost, nothing silent: one test per class of fault, in-process where
the behaviour does not need a script around it."""

import json
import os
import time
import warnings

import numpy as np
import pytest
import torch

from navfail.checks import ConfigError
from tests.conftest import ROOT, config_dir

# ---------------------------------------------------------------- files and caches


def test_atomic_writer_refuses_overwrite_and_cleans_only_stale_temps(tmp_path):
    from navfail.files import STALE_AFTER_S, atomic_write

    out = tmp_path / "result.json"
    stale, fresh = tmp_path / "result.json.abc.tmp", tmp_path / "result.json.def.tmp"
    for f in (stale, fresh):
        f.write_text("partial")
    old = time.time() - 2 * STALE_AFTER_S
    os.utime(stale, (old, old))
    atomic_write(out, lambda tmp: tmp.write_text("1"))
    assert out.read_text() == "1"
    assert not stale.exists() and fresh.exists()  # a live writer's file is left alone
    with pytest.raises(FileExistsError, match="refusing to overwrite"):
        atomic_write(out, lambda tmp: tmp.write_text("2"), overwrite=False)
    assert out.read_text() == "1"

    def boom(tmp):
        tmp.write_text("half")
        raise OSError(28, "No space left on device")

    with pytest.raises(OSError, match="No space left"):
        atomic_write(out, boom)
    assert out.read_text() == "1"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.json", fresh.name]


def test_a_cache_that_cannot_be_written_costs_the_cache_not_the_result(tmp_path,
                                                                       monkeypatch):
    from navfail.data import cache
    from navfail.data.simulated import load_episodes
    from navfail.sim import SimConfig

    cfg = SimConfig.from_dict({"n_episodes": 3})
    blocker = tmp_path / "cache_is_a_file"
    blocker.write_text("not a folder")
    with pytest.warns(RuntimeWarning, match="cache not written"):
        ep, hit = load_episodes(cfg, 0, blocker)
    assert ep.n_episodes == 3 and not hit and blocker.read_text() == "not a folder"

    def full(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(cache, "save", full)
    with pytest.warns(RuntimeWarning, match="No space left"):
        ep2, _ = load_episodes(cfg, 0, tmp_path / "cache")
    assert np.array_equal(ep.x, ep2.x)


def test_stored_result_of_the_wrong_shape_is_discarded(tmp_path):
    import hashlib

    from study import reproduce as R

    path = tmp_path / "models-x.json"
    bad = {"no": "tables"}
    path.write_text(json.dumps({"sha256": hashlib.sha256(R._canonical(bad).encode())
                                .hexdigest(), "result": bad}))
    res, why = R._load_result(path)
    assert res is None and "no tables" in why and not path.exists()
    R.store_result(path, {"tables": {}, "facts": {"x": np.float64(0.5)}})
    assert R._load_result(path) == ({"tables": {}, "facts": {"x": 0.5}}, None)


# ---------------------------------------------------------------- configs are code


@pytest.mark.parametrize("cfg, where", [
    ({"_target_": "torch.load", "f": "payload.pt", "weights_only": False}, "model._target_"),
    ({"_target_": "navfail.models.LightningEstimator", "arch": "lr",
      "optimizer": {"_target_": "os.system", "_partial_": True}}, "model.optimizer._target_"),
])
def test_only_allow_listed_targets_are_instantiated(cfg, where):
    from navfail.models.factory import estimator_factory

    with pytest.raises(ConfigError, match=rf"{where}: '.*' is not allowed \(configs are code"):
        estimator_factory(cfg)


@pytest.mark.parametrize("over, msg", [
    ({"max_epochs": -5}, "model.max_epochs: must be an integer >= 1, got -5"),
    ({"max_epochs": "ten"}, "model.max_epochs: must be an integer >= 1, got 'ten'"),
    ({"batch_size": 0}, "model.batch_size: must be an integer >= 1, got 0"),
    ({"arch": "rnn"}, "model.arch: unknown 'rnn'; allowed: lr, mlp, conv1d"),
])
def test_model_settings_are_checked_before_any_data(over, msg):
    from omegaconf import OmegaConf

    from navfail.models.factory import estimator_factory

    cfg = OmegaConf.to_container(OmegaConf.load(ROOT / "configs" / "model" / "mlp.yaml"))
    with pytest.raises(ConfigError, match=msg):
        estimator_factory(cfg | over)


def _compose(name, overrides):
    from hydra import compose, initialize_config_dir

    os.environ.setdefault("NAVFAIL_ROOT", str(ROOT))
    with initialize_config_dir(str(config_dir(name)), version_base="1.3"):
        return compose(name, overrides=overrides)


@pytest.mark.parametrize("override, msg", [
    ("seed=abc", "seed: must be an integer >= 0, got 'abc'"),
    ("threshold=high", "threshold: must be a finite number in [0, 1], got 'high'"),
    ("model.max_epochs=-5", "model.max_epochs: must be an integer >= 1, got -5"),
])
def test_train_settings_fail_with_navfail_errors(override, msg):
    from navfail.jobs.train import run as train

    with pytest.raises(ConfigError, match=msg.replace("[", r"\[").replace("(", r"\(")):
        train(_compose("train", [override]))


def test_closed_loop_and_bench_arguments():
    from study.closed_loop import check_config

    with pytest.raises(ConfigError, match="eval_episodes: must be an integer >= 1, got 'few'"):
        check_config(_compose("closed_loop", ["eval_episodes=few"]))
    import subprocess
    import sys

    for arg in ("--closed-loop-episodes=-1", "--repeats=0", "--reference-episodes=0"):
        r = subprocess.run([sys.executable, "-m", "benchmarks", "sim", arg], cwd=ROOT,
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and "must be an integer >= 1" in r.stderr, (arg, r.stderr)
        assert "Traceback" not in r.stderr


def test_a_bench_output_under_a_file_is_refused_before_any_work(tmp_path):
    """``--out-dir`` under a file: one line naming it, before the benchmark runs (the
    benchmark would otherwise measure for a minute and die writing)."""
    from benchmarks.__main__ import main

    (tmp_path / "a_file").write_text("x")
    with pytest.raises(SystemExit) as e:
        main(["all", "--out-dir", str(tmp_path / "a_file" / "bench")])
    assert e.value.code == 2


# ---------------------------------------------------------------- data that cannot work


def test_window_or_horizon_longer_than_every_episode_is_refused(tmp_path):
    from navfail.data.load import load_table

    with pytest.raises(ConfigError, match=r"window \+ horizon = 10 \+ 100000 = 100010 steps "
                                          r"exceeds data.world.max_steps = 500"):
        load_table({"n_episodes": 3, "windows": {"horizon": 100_000}}, 0, None)
    assert not (tmp_path / "cache").exists()
    with pytest.raises(ConfigError, match=r"exceeds the longest simulated episode \(\d+ steps "
                                          r"of 3\)"):
        load_table({"n_episodes": 3, "world": {"max_steps": 5000},
                    "windows": {"horizon": 4000}}, 0, None)


def test_simulation_that_cannot_fit_in_memory_is_refused_before_allocating():
    from navfail.sim import SimConfig, simulate

    cfg = SimConfig.from_dict({"n_episodes": 2000, "world": {"max_steps": 1_000_000_000}})
    with pytest.raises(ConfigError, match=r"data.world.max_steps: 2,000 episodes x "
                                          r"1,000,000,000 steps need about [\d,.]+ GiB"):
        simulate(cfg, 0)


def test_uci_file_with_too_few_rows_is_refused(tmp_path):
    from navfail.data.uci import DEFAULT_PATH, build_uci_table

    few = tmp_path / "few.data"
    few.write_text("\n".join(DEFAULT_PATH.read_text().splitlines()[:8]) + "\n")
    with pytest.raises(ConfigError, match=r"few.data: 8 data rows; windows of 10 steps with "
                                          r"a 5-step horizon need at least 15"):
        build_uci_table(few, verify=False)


# ---------------------------------------------------------------- the Python API


@pytest.mark.parametrize("call, msg", [
    (lambda sim, cfg: sim.simulate(cfg, -1), "seed: must be an integer >= 0, got -1"),
    (lambda sim, cfg: sim.simulate(cfg, 1.5), "seed: must be an integer >= 0, got 1.5"),
    (lambda sim, cfg: sim.simulate(cfg, 0, np.array([0.5])), "episode_ids: must be integers"),
    (lambda sim, cfg: sim.simulate(cfg, 0, np.array([7])), r"episode_ids: must lie in \[0, 2\)"),
    (lambda sim, cfg: sim.SimConfig(n_episodes=-1),
     "SimConfig.n_episodes: must be an integer >= 1"),
])
def test_simulator_api_refuses_bad_arguments(call, msg):
    from navfail import sim

    with pytest.raises(ConfigError, match=msg):
        call(sim, sim.SimConfig.from_dict({"n_episodes": 2}))


def test_environment_api_refuses_bad_arguments():
    from navfail.sim.env import NavigationEnv

    with pytest.raises(ConfigError, match="seed: must be an integer >= 0, got -3"):
        NavigationEnv(seed=-3)
    env = NavigationEnv(seed=0)
    with pytest.raises(ConfigError, match=r"step: call reset\(\) first"):
        env.step([0.5, 0.0])
    for options, msg in (({"episode": -2}, "options.episode: must be an integer >= 0"),
                         ({"episode": 1.5}, "options.episode: must be an integer >= 0"),
                         ({"bogus": 1}, "options.bogus: unknown setting"),
                         ("episode=1", "options: must be a dict")):
        with pytest.raises(ConfigError, match=msg):
            env.reset(options=options)
    with pytest.raises(ConfigError, match="seed: must be an integer >= 0"):
        env.reset(seed="x")
    env.reset(options={"episode": 1})
    env.step(env.controller_command())


# ---------------------------------------------------------------- monitor files


def test_files_that_are_not_monitors_are_named(tmp_path):
    from navfail.monitor.module import load_script, script
    from navfail.monitor.streaming import StreamingMonitor

    text = tmp_path / "notes.txt"
    text.write_text("hello")
    ckpt = tmp_path / "model.ckpt"
    torch.save({"state_dict": {"w": torch.zeros(2)}}, ckpt)
    other = tmp_path / "linear.pt"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        torch.jit.save(script(torch.nn.Linear(2, 1)), str(other))
    for path, msg in ((text, "is not a TorchScript file"), (ckpt, "is not a TorchScript file"),
                      (other, "is TorchScript but not a navfail monitor"),
                      (tmp_path / "missing.pt", "no such file")):
        with pytest.raises(ConfigError, match=f"monitor: .*{msg}"):
            load_script(path)
        with pytest.raises(ConfigError, match=msg):
            StreamingMonitor(path)
    # a torch.export program scores whole windows: refused by name, with what to stream
    with pytest.raises(ConfigError, match=r"monitor: .*monitor\.pt2 is a torch\.export "
                                          r"program.*format=torchscript"):
        StreamingMonitor(tmp_path / "monitor.pt2")


def test_uci_gap_must_cover_window_and_horizon():
    from navfail.data.load import load_table

    with pytest.raises(ConfigError, match=r"data.gap: must be an integer >= window \+ horizon "
                                          r"= 10 \+ 5 = 15, got 3"):
        load_table({"kind": "uci", "gap": 3}, 0, None)
    t = load_table({"kind": "uci", "gap": 15}, 0, None)
    assert len(t) > 5000


def test_corrupt_cache_in_a_read_only_folder_is_left_unused(tmp_path, monkeypatch):
    """Read-only cache folder with a corrupt cache: warned, rebuilt in memory, not used."""
    import pathlib

    from navfail.data import cache
    from navfail.data.simulated import cache_path, load_episodes
    from navfail.sim import SimConfig, simulate

    cfg = SimConfig.from_dict({"n_episodes": 2})
    path = cache_path(cfg, 0, tmp_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"PK\x03\x04 truncated")

    def denied(*a, **k):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(pathlib.Path, "unlink", denied)
    monkeypatch.setattr(cache, "save", denied)
    with pytest.warns(RuntimeWarning, match="Permission denied"):
        ep, hit = load_episodes(cfg, 0, tmp_path)
    assert not hit and np.array_equal(ep.x, simulate(cfg, 0).x)
    assert path.read_bytes() == b"PK\x03\x04 truncated"


@pytest.mark.slow  # in .ci/run (make test-all), not make test: trains a monitor
def test_the_closed_loop_benchmark_runs_on_the_study_configs(tmp_path):
    """The closed-loop benchmark reads the study's closed-loop config (study/configs/):
    it runs end to end at a small size and writes its figures."""
    import json

    from benchmarks.__main__ import main

    assert main(["closed_loop", "--closed-loop-episodes", "10",
                 "--reference-closed-loop-episodes", "2", "--repeats", "1",
                 "--out-dir", str(tmp_path)]) == 0
    got = json.loads((tmp_path / "closed_loop.json").read_text())
    assert got["episodes"] == 10 and got["reference_episodes"] == 2
