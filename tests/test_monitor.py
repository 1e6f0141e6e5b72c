"""The exported TorchScript monitor: export, navfail-free loading, parity, validation,
streaming, and closed-loop determinism."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from navfail.checks import ConfigError
from navfail.monitor.module import load_script
from tests.conftest import ROOT, child_env, script_in_process, train_in_process

DATA = ["data.n_episodes=40", "data.windows.n_normal=800"]


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A small MLP trained as scripts/train.py trains it (in this process) and exported by
    scripts/export.py (its smoke test: a second interpreter)."""

    tmp = tmp_path_factory.mktemp("monitor")
    env = child_env(NAVFAIL_CACHE_DIR=str(tmp / "cache"), NAVFAIL_ROOT=str(ROOT))
    got = train_in_process([*DATA, "model=mlp", "weighting=fixed", "fold=0",
                            "model.max_epochs=3", "tensorboard=false",
                            f"paths.cache_dir={tmp / 'cache'}",
                            f"paths.checkpoint_dir={tmp / 'ckpt'}"], tmp / "run")
    ckpt = got["folds"][0]["checkpoint"]
    out = tmp / "monitor.pt"
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "export.py"), f"ckpt={ckpt}",
                        f"out={out}", f"hydra.run.dir={tmp}/export"], capture_output=True,
                       text=True, env=env, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    return {"ckpt": ckpt, "monitor": out, "tmp": tmp, "env": env}


@pytest.fixture(scope="module")
def test_fold():
    from navfail.data.datamodules import NavDataModule
    from navfail.data.simulated import build_sim_table
    from navfail.sim import SimConfig, simulate

    cfg = SimConfig.from_dict({"n_episodes": 40})
    table = build_sim_table(simulate(cfg, 0), cfg, n_normal=800)
    dm = NavDataModule(table, 0, weighting="adaptive")
    return table.raw[dm.idx.test]


def test_loads_without_navfail(trained, test_fold):
    np.save(trained["tmp"] / "x.npy", test_fold[:16])
    code = f"""
import sys, json
sys.modules["navfail"] = None  # importing navfail now fails
import numpy as np, torch
m = torch.jit.load({str(trained["monitor"])!r})
meta = json.loads(m.metadata)
p, a = m(torch.from_numpy(np.load({str(trained["tmp"] / "x.npy")!r})))
assert p.shape == (16,) and a.dtype == torch.bool
extra = {{"navfail.json": ""}}
torch.jit.load({str(trained["monitor"])!r}, _extra_files=extra)
assert json.loads(extra["navfail.json"]) == meta
print(json.dumps({{"channels": meta["channels"], "window": meta["window"],
                  "weighting": meta["weighting"]["scheme"], "has_metrics": "hsr" in meta["metrics"],
                  "version": meta["navfail_version"], "horizon": meta["horizon"]}}))
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert info["channels"] == ["x", "y", "theta", "v", "omega", "r0", "r1", "r2", "r3", "r4",
                                "clearance"]
    assert (info["window"], info["horizon"], info["weighting"]) == (10, 50, "fixed")
    assert info["has_metrics"] and info["version"] != "unknown"


def test_parity_with_the_python_pipeline(trained, test_fold):
    from navfail.features import FeatureExtractor, extract_features
    from navfail.models.lightning import LitClassifier

    ck = torch.load(trained["ckpt"], map_location="cpu", weights_only=True)
    meta, scalers = ck["navfail"], ck["navfail"]["scalers"]
    lit = LitClassifier(**{k: v for k, v in ck["hyper_parameters"].items()})
    lit.load_state_dict(ck["state_dict"])
    lit.eval()
    fx = FeatureExtractor(**meta["feature_config"])  # the fold's (clearance channel) setup
    x = (extract_features(test_fold, fx) - np.array(scalers["feature_mean"], np.float32)
         ) / np.array(scalers["feature_std"], np.float32)
    with torch.inference_mode():
        ref = torch.sigmoid(lit(torch.from_numpy(x))).numpy()
    m = load_script(trained["monitor"])
    p, alert = m(torch.from_numpy(test_fold))
    assert np.abs(p.numpy() - ref).max() <= 1e-6
    assert np.array_equal(alert.numpy(), ref >= meta["threshold"])


def test_input_validation(trained, test_fold):
    m = load_script(trained["monitor"])
    x = torch.from_numpy(test_fold[:4].copy())
    for bad, msg in ((x[:, :9], "windows of 10 steps"), (x[:, :, :9], "expected 11 channels"),
                     (x[0], "batch of windows")):
        with pytest.raises(Exception, match=msg):
            m(bad)
    y = x.clone()
    y[1, 3, 2] = float("nan")
    with pytest.raises(Exception, match="pose or velocity"):
        m(y)
    y = x.clone()
    y[1, 3, 6] = -1.0
    with pytest.raises(Exception, match="range readings must be >= 0"):
        m(y)
    # a dropped reading (NaN or +inf) is the same as no echo at maximum range
    a, b, c = x.clone(), x.clone(), x.clone()
    a[2, 5, 7], b[2, 5, 7], c[2, 5, 7] = float("nan"), float("inf"), 5.0
    assert torch.equal(m(a)[0], m(c)[0]) and torch.equal(m(b)[0], m(c)[0])


def _one_episode_steps() -> np.ndarray:
    """Episode 0 of two simulated with seed 9, one row of every monitor channel a tick."""
    from navfail.sim import SimConfig, simulate

    ep = simulate(SimConfig.from_dict({"n_episodes": 2}), 9)
    return np.concatenate([np.stack([ep.x, ep.y, ep.theta, ep.v, ep.omega], 1),
                           ep.readings, ep.clearance[:, None]], 1)[ep.episode_slice(0)]


def test_streaming_equals_batch(trained):
    from navfail.monitor.streaming import StreamingMonitor

    steps = _one_episode_steps().astype(np.float32)
    sm = StreamingMonitor(trained["monitor"])
    outs = [sm.push(st) for st in steps[:60]]
    assert [o.ready for o in outs[:10]] == [False] * 9 + [True]
    assert outs[0].steps_needed == 9 and np.isnan(outs[0].probability)
    wins = np.stack([steps[t - 9:t + 1] for t in range(9, 60)])
    p, _ = load_script(trained["monitor"])(torch.from_numpy(wins))
    got = np.array([o.probability for o in outs[9:]])
    assert np.abs(got - p.numpy()).max() <= 1e-6
    named = dict(zip(sm.channels, steps[0], strict=True))
    sm.reset()
    assert not sm.push(named).ready
    with pytest.raises(ValueError, match="step: expected 11 values"):
        sm.push([1.0, 2.0])


def test_a_mission_in_another_frame_scores_as_the_training_mission(trained):
    """The same drive in odometry that starts at (0, 0), and in a frame turned by 30 deg
    and shifted by (-6, +4) m: given its mission, the monitor scores it as the drive in
    the training frame (to float32 rounding); without it, the probabilities move."""
    import math

    from navfail.monitor.streaming import StreamingMonitor

    steps = _one_episode_steps().astype(np.float64)
    ref = StreamingMonitor(trained["monitor"])
    (sx, sy), (gx, gy) = ref.training_mission
    want = np.array([ref.push(st).probability for st in steps])[9:]
    a, (tx, ty) = math.radians(30.0), (-6.0, 4.0)
    c, si = math.cos(a), math.sin(a)

    def move(x, y):
        return c * (x - sx) - si * (y - sy) + tx, si * (x - sx) + c * (y - sy) + ty

    moved = steps.copy()
    moved[:, 0], moved[:, 1] = move(steps[:, 0], steps[:, 1])
    moved[:, 2] = np.arctan2(np.sin(steps[:, 2] + a), np.cos(steps[:, 2] + a))
    sm = StreamingMonitor(trained["monitor"], mission=(move(sx, sy), move(gx, gy)))
    got = np.array([sm.push(st).probability for st in moved])[9:]
    assert np.abs(got - want).max() <= 1e-4
    naive = StreamingMonitor(trained["monitor"])
    wrong = np.array([naive.push(st).probability for st in moved])[9:]
    assert np.abs(wrong - want).max() > 1e-2  # the frame matters: the mission fixes it
    sm.set_mission(((0.0, 0.0), (18.0 * c, 18.0 * si)))  # the next goal: a new window
    assert sm.steps_needed() == sm.window
    with pytest.raises(ValueError, match=r"mission: the goal .* must differ from the start"):
        sm.set_mission(((1.0, 1.0), (1.0, 1.0)))
    with pytest.raises(ValueError, match=r"mission: .*give \(\(start_x, start_y\)"):
        sm.set_mission((1.0, 2.0))


def test_trees_and_foreign_checkpoints_are_refused(tmp_path, trained):
    from navfail.training.export import export_monitor

    fake = tmp_path / "rf.ckpt"
    torch.save({"hyper_parameters": {"arch": "rf"}, "state_dict": {}}, fake)
    with pytest.raises(ValueError, match=r"tree models .* cannot be exported"):
        export_monitor(fake, tmp_path / "m.pt")
    with pytest.raises(ValueError, match="no such file"):
        export_monitor(tmp_path / "missing.ckpt", tmp_path / "m.pt")
    assert not (tmp_path / "m.pt").exists()


@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_closed_loop_is_deterministic_and_no_monitor_matches_the_simulator(trained):

    from navfail.cli import data_config
    from navfail.sim import SimConfig, simulate
    from tests.oracles.closed_loop_step import run_condition

    base = data_config("sim_collision", ROOT / "configs")
    base.pop("windows")
    cfg = SimConfig.from_dict(base | {"n_episodes": 6})
    m = load_script(trained["monitor"])
    a = run_condition(cfg, 3, 6, m)
    b = run_condition(cfg, 3, 6, m)
    assert json.dumps(a) == json.dumps(b)  # NaN-safe equality
    none = run_condition(cfg, 3, 6, None)
    assert none["timesteps"] == simulate(cfg, 3).n_steps
    assert none["slowed_fraction"] == 0.0


@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_closed_loop_script(tmp_path, script_env, capsys, monkeypatch):
    code, stdout, err = script_in_process("closed_loop", [
        "monitors=[lr]", "rules=[rule_clearance]", "train_seeds=[0]", "models.lr.max_epochs=3",
        "data.n_episodes=30", "data.windows.n_normal=600", "eval_episodes=4",
        "weightings=[fixed]", "policies=[scale]", "debounce=[[1,1]]", "rule_distances=[0.8]",
        "oracle_levels=[3]", "target_fprs=[0.1]", "sensitivity_max_steps=null", "n_boot=100",
        "adapt.rounds=1", "adapt.episodes=4", "adapt.policy=scale", "adapt.stride=5",
        "drive_threads=1", f"hydra.run.dir={tmp_path}/run"], capsys, monkeypatch, script_env)
    assert code == 0, err[-3000:]
    assert stdout.index("fixed before the first episode") < stdout.index("no monitor")
    for f in ("closed_loop.json", "closed_loop.csv", "closed_loop.md", "closed_loop.png",
              "closed_loop_episodes.npz"):
        assert (tmp_path / "run" / f).exists()
    out = json.loads((tmp_path / "run" / "closed_loop.json").read_text())
    names = ["no monitor", "response always on", "oracle (collision, h=50; privileged)",
             "lr fixed FPR 0.1", "lr fixed t=0.5", "rule_clearance FPR 0.1",
             "rule_clearance d=0.8 m"]
    assert [r["name"] for r in out["records"]] == names + names  # seen, then held-out maps
    assert [r["maps"] for r in out["records"]] == ["seen"] * 7 + ["held-out"] * 7
    assert [r["kind"] for r in out["records"][:7]] == ["none", "always", "oracle", "learned",
                                                      "learned", "rule", "rule"]
    assert "rules fixed before the run" in out["verdict"]["text"]
    # it ends with the verdict it reached, and its Markdown says it as a table
    assert stdout.strip().splitlines()[-1].startswith(
        f"Verdict: **{out['verdict']['status']}** on ")
    md = (tmp_path / "run" / "closed_loop.md").read_text()
    assert "## Verdict" in md and "| success floor |" in md
    assert max(len(line) for line in md.splitlines()) < 1000
    assert [r["round"] for r in out["adapt"]] == [0, 1]  # on-policy retraining, one round
    assert out["adapt"][1]["on_policy_windows"] > 0
    for r in out["adapt"]:  # the time on split by the counterfactual label of each tick
        assert 0 <= r["in_loop_fpr"] <= 1 and 0 <= r["in_loop_positive_share"] <= 1
        assert 0 < r["no_monitor_positive_share"] <= 1
        assert "of the others" in out["verdict"]["q3"]["text"]
    assert out["verdict"]["q3"]["outcome"] in ("helps", "hurts", "neither")
    # example episodes as ROS 2 bags (MCAP), read back with rosbags
    from rosbags.highlevel import AnyReader

    assert out["examples"] and out["examples"][0].endswith("no_monitor__scale_x0.3")
    for bag in out["examples"]:
        with AnyReader([Path(bag)]) as reader:
            counts: dict = {}
            for con, _, raw in reader.messages():
                counts[con.topic] = counts.get(con.topic, 0) + 1
                if con.topic == "/scan":
                    scan = reader.deserialize(raw, con.msgtype)
        assert set(counts) == {"/odom", "/scan", "/navfail/risk", "/navfail/alert"}, counts
        assert counts["/odom"] == counts["/scan"] >= counts["/navfail/risk"] > 0
        assert len(scan.ranges) == 5 and scan.range_max == 5.0
    code, _, err = script_in_process("closed_loop", ["policies=[hover]",
                                                     f"hydra.run.dir={tmp_path}/bad"],
                                     capsys, monkeypatch, script_env)
    assert code == 2 and "policies: unknown 'hover'" in err
    code, _, err = script_in_process("closed_loop", ["drive_threads=-1",
                                                     f"hydra.run.dir={tmp_path}/bad2"],
                                     capsys, monkeypatch, script_env)
    assert code == 2 and "drive_threads" in err


def test_push_checks_each_step_as_it_arrives(trained, test_fold):
    m = load_script(trained["monitor"])
    m.reset()
    bad = torch.from_numpy(test_fold[0, 0].copy())
    bad[0] = float("nan")
    with pytest.raises(Exception, match="step: pose or velocity"):
        m.push(bad)  # the first step, long before the buffer is full
    assert m.steps_needed() == 10  # the bad step never entered the buffer
    dropped = torch.from_numpy(test_fold[0, 0].copy())
    dropped[6] = float("inf")  # no echo: kept, as the maximum range
    m.push(dropped)
    assert m.steps_needed() == 9


@pytest.fixture(scope="module")
def portable(trained):
    """The trained monitor exported as ONNX and as a torch.export program."""
    from navfail.training.export import export_monitor

    tmp = trained["tmp"]
    return {"onnx": export_monitor(trained["ckpt"], tmp / "m.onnx", fmt="onnx"),
            "export": export_monitor(trained["ckpt"], tmp / "m.pt2", fmt="export")}


def _edge_windows(test_fold: np.ndarray, n: int = 10_000) -> np.ndarray:
    """``n`` windows: the test fold tiled, a third with dropouts (NaN, +inf), readings at
    and beyond the maximum range, and zero velocity."""
    rng = np.random.default_rng(0)
    x = np.resize(test_fold, (n, *test_fold.shape[1:])).copy()
    rows = rng.random(n)
    ranges = x[:, :, 5:]
    drop = (rows < 0.33)[:, None, None] & (rng.random(ranges.shape) < 0.3)
    ranges[drop] = np.where(rng.random(int(drop.sum())) < 0.5, np.nan, np.inf)
    far = (rows >= 0.33) & (rows < 0.5)
    ranges[far] = np.where(rng.random(ranges[far].shape) < 0.5, 5.0, 7.5)
    x[(rows >= 0.5) & (rows < 0.6), :, 3:5] = 0.0
    return x.astype(np.float32)


def _three(trained, portable, x: np.ndarray) -> dict[str, np.ndarray]:
    from navfail.monitor.formats import load_program, onnx_session

    out = {"torchscript": load_script(trained["monitor"])(torch.from_numpy(x))[0]
           .numpy()}
    sess, meta = onnx_session(portable["onnx"])
    out["onnx"] = sess.run(None, {"raw": x})[0]
    prog, meta2 = load_program(portable["export"])
    with torch.no_grad():
        out["export"] = prog(torch.from_numpy(x))[0].numpy()
    assert meta == meta2 == json.loads(load_script(trained["monitor"]).metadata)
    return out


def test_three_formats_agree_on_ten_thousand_windows(trained, portable, test_fold):
    x = _edge_windows(test_fold)
    p = _three(trained, portable, x)
    for fmt in ("onnx", "export"):
        assert p[fmt].shape == (10_000,)
        assert np.abs(p[fmt] - p["torchscript"]).max() <= 1e-5, fmt


def test_portable_formats_fail_safe(trained, portable, test_fold):
    from navfail.monitor.formats import load_program, onnx_session

    x = np.repeat(test_fold[:1], 4, axis=0).astype(np.float32)
    x[0, 3, 0] = np.nan  # pose not a number
    x[1, 2, 3] = np.float32(3e38)  # velocity at the float32 limit
    x[2, 5, 6] = -1.0  # a negative range
    sess, _ = onnx_session(portable["onnx"])
    prog, _ = load_program(portable["export"])
    thr = json.loads(load_script(trained["monitor"]).metadata)["threshold"]
    with torch.no_grad():
        prog_out = [t.numpy() for t in prog(torch.from_numpy(x))]
    for p, alert in (sess.run(None, {"raw": x}), prog_out):
        assert not np.isnan(p).any()  # never NaN, even at the float32 limit
        assert (p[:3] == 1.0).all() and alert[:3].all()  # fail-safe alerts
        np.testing.assert_array_equal(alert, p >= thr)
    # TorchScript raises on NaN pose, impossible velocity and negative ranges
    ts = load_script(trained["monitor"])
    with pytest.raises(Exception, match=r"channel 'v' is beyond \+-1e6 \(must be finite"):
        ts(torch.from_numpy(x[1:2]))
    with pytest.raises(Exception):  # noqa: B017 - the runtimes raise their own errors
        sess.run(None, {"raw": x[:, :, :9]})
    with pytest.raises(Exception):  # noqa: B017
        prog(torch.from_numpy(x[:, :, :9]))


def _edge_stream(n_episodes: int = 3, seed: int = 9) -> np.ndarray:
    """Simulated steps of several episodes back to back, with dropouts (NaN, +inf),
    readings at and beyond the maximum range, and standstills, as one stream."""
    from navfail.sim import SimConfig, simulate

    ep = simulate(SimConfig.from_dict({"n_episodes": n_episodes}), seed)
    steps = np.concatenate([np.stack([ep.x, ep.y, ep.theta, ep.v, ep.omega], 1),
                            ep.readings, ep.clearance[:, None]], 1).astype(np.float32)
    rng = np.random.default_rng(1)
    n = len(steps)
    r = steps[:, 5:]
    kind = rng.random(n)
    drop = (kind < 0.1)[:, None] & (rng.random(r.shape) < 0.4)
    r[drop] = np.where(rng.random(int(drop.sum())) < 0.5, np.nan, np.inf)
    far = (kind >= 0.1) & (kind < 0.2)
    r[far] = np.where(rng.random(r[far].shape) < 0.5, 5.0, 7.5)
    steps[(kind >= 0.2) & (kind < 0.3), 3:5] = 0.0
    return steps


def _windows(steps: np.ndarray, w: int = 10) -> np.ndarray:
    return np.lib.stride_tricks.sliding_window_view(steps, w, axis=0).transpose(0, 2, 1)


def test_incremental_statistics_equal_the_full_recomputation():
    """Over a stream longer than the re-summation period, with edge cases, the running
    statistics give the scripted extractor's features on every window."""
    from navfail.features import FeatureExtractor
    from navfail.monitor.incremental import RESYNC, WindowStatistics
    from navfail.monitor.module import Monitor

    steps = _edge_stream(n_episodes=6)
    assert len(steps) > 2 * RESYNC
    fx = FeatureExtractor(clearance=True)
    m = Monitor(fx, torch.nn.Identity(), False, torch.zeros(21), torch.ones(21),
                torch.zeros(11), torch.ones(11), 0.5, 10)
    clean = m._clean(torch.from_numpy(steps), "raw").numpy()
    full = fx(torch.from_numpy(_windows(clean).copy())).numpy()
    ws = WindowStatistics(clearance=True)
    got = [ws.features() for row in clean.tolist() if ws.push(row)]
    assert len(got) == len(full)
    err = np.abs(np.array(got) - full) / np.maximum(np.abs(full), 1.0)
    assert err.max() <= 1e-5  # float32 rounding of the scripted extractor
    with pytest.raises(RuntimeError, match="more steps needed"):
        WindowStatistics().features()


@pytest.mark.parametrize("clearance", [True, False])
def test_batched_statistics_equal_the_full_recomputation(clearance):
    """Four streams advanced together (the lockstep loop's path), with dropouts, readings
    at and beyond the maximum range and standstills, give the scripted extractor's
    features on every window of every stream; bad rows are refused as the monitor does."""
    from navfail.features import FeatureExtractor
    from navfail.monitor.module import Monitor
    from study.closed_loop.batch_features import BatchWindowStatistics

    steps = _edge_stream(n_episodes=4)
    if not clearance:
        steps = steps[:, :10]
    c = steps.shape[1]
    t = len(steps) // 4
    streams = steps[:4 * t].reshape(4, t, c)  # (stream, tick, channel)
    fx = FeatureExtractor(clearance=clearance)
    m = Monitor(fx, torch.nn.Identity(), False, torch.zeros(21), torch.ones(21),
                torch.zeros(c), torch.ones(c), 0.5, 10)
    bs = BatchWindowStatistics(4, clearance=clearance)
    got = []
    for k in range(t):
        if bs.push(bs.clean(streams[:, k])):
            got.append(bs.features())
    got = np.stack(got, axis=1)  # (stream, window, feature)
    for e in range(4):
        clean = m._clean(torch.from_numpy(streams[e]), "raw").numpy()
        full = fx(torch.from_numpy(_windows(clean).copy())).numpy()
        assert got[e].shape == full.shape
        err = np.abs(got[e] - full) / np.maximum(np.abs(full), 1.0)
        assert err.max() <= 1e-5  # float32 rounding of the scripted extractor
    bad = streams[:, 0].copy()
    bad[2, 1] = np.nan
    with pytest.raises(ConfigError, match="channel 'y'"):
        bs.clean(bad)
    bad = streams[:, 0].copy()
    bad[0, 6] = -1.0
    with pytest.raises(ConfigError, match="must be >= 0"):
        bs.clean(bad)
    bs.reset()
    with pytest.raises(RuntimeError, match="10 more steps needed"):
        bs.features()


def _hand_made_meta(arch: str):
    """The record of a monitor built by hand (no training): the paper's 11 channels."""
    from navfail.features import FEATURE_NAMES, FeatureExtractor
    from navfail.monitor.meta import MonitorMeta

    channels = ("x", "y", "theta", "v", "omega", "r0", "r1", "r2", "r3", "r4", "clearance")
    return MonitorMeta(
        channels=channels, channel_units=("m",) * 11, window=10, horizon=50,
        feature_names=FEATURE_NAMES, feature_config=FeatureExtractor(clearance=True).config(),
        model=arch, arch=arch, weighting={"scheme": "none", "params": {}}, data="hand-made",
        data_fingerprint=None, fold=0, seed=0, n_folds=5, protocol="group_kfold",
        threshold=0.5, sensing="paper", layouts=None,
        beam_angles_deg=(-90.0, -45.0, 0.0, 45.0, 90.0), metrics=None, calibration=None)


@pytest.mark.parametrize("arch", ["lr", "mlp", "conv1d"])
def test_streaming_push_equals_the_batch_monitor(arch):
    """``StreamingMonitor.push`` (incremental statistics, NumPy network for lr/mlp) gives
    the scripted monitor's batch probabilities and alerts on every window of a stream."""
    from navfail.features import FeatureExtractor
    from navfail.models.networks import build_net
    from navfail.monitor.module import Monitor, script
    from navfail.monitor.streaming import StreamingMonitor

    torch.manual_seed(0)
    net = build_net(arch, n_features=21, n_channels=11).eval()
    meta = json.dumps(_hand_made_meta(arch).to_dict())
    m = script(Monitor(FeatureExtractor(clearance=True), net, arch == "conv1d",
                       torch.randn(21), torch.rand(21) + 0.5, torch.randn(11),
                       torch.rand(11) + 0.5, 0.5, 10, meta))
    steps = _edge_stream(n_episodes=2, seed=4)[:600]
    sm = StreamingMonitor(m)
    assert sm.fast is not None
    outs = [sm.push(st) for st in steps]
    p, alert = m(torch.from_numpy(_windows(steps).copy()))
    got = np.array([o.probability for o in outs[9:]])
    assert np.abs(got - p.numpy()).max() <= 1e-5
    sure = np.abs(p.numpy() - 0.5) > 1e-5
    assert np.array_equal(np.array([o.alert for o in outs[9:]])[sure], alert.numpy()[sure])
    sm.fast = None  # any other network: the monitor's own TorchScript network
    sm.reset()
    slow = np.array([sm.push(st).probability for st in steps[:40]])
    assert np.abs(slow[9:] - got[:31]).max() <= 1e-5


def test_streaming_push_refuses_bad_steps_and_keeps_its_buffer(trained):
    from navfail.monitor.streaming import StreamingMonitor

    sm = StreamingMonitor(trained["monitor"])
    good = [1.0, 1.0, 0.5, 0.4, 0.0, 2.0, 3.0, 4.0, 5.0, 5.0, 1.5]
    for _ in range(4):
        sm.push(good)
    for bad, msg in (([*good[:3], float("nan"), *good[4:]], "channel 'v' is NaN"),
                     ([*good[:1], 2e6, *good[2:]], "channel 'y' is beyond"),
                     ([*good[:6], -0.5, *good[7:]], "range reading 'r1' is -0.5"),
                     (["a"] * 11, "expected one timestep of 11 numbers"),
                     ({"x": 1.0}, "missing channels")):
        with pytest.raises(ValueError, match=msg):
            sm.push(bad)
    assert sm.steps_needed() == 6  # no bad step entered the buffer
    dropped = [*good[:5], float("inf"), float("nan"), *good[7:]]
    assert sm.push(dropped).steps_needed == 5  # no echo: kept, as the maximum range


def test_export_never_destroys_a_file(trained, tmp_path):
    import hashlib

    from navfail.training.export import export_monitor

    ckpt = trained["ckpt"]
    before = hashlib.sha256(open(ckpt, "rb").read()).hexdigest()
    with pytest.raises(ConfigError, match="is the checkpoint being exported"):
        export_monitor(ckpt, ckpt)
    out = tmp_path / "m.pt"
    export_monitor(ckpt, out)
    first = out.read_bytes()
    with pytest.raises(ConfigError, match="exists; pass overwrite=true to replace it"):
        export_monitor(ckpt, out, threshold=0.3)
    assert out.read_bytes() == first
    export_monitor(ckpt, out, threshold=0.3, overwrite=True)
    assert json.loads(load_script(out).metadata)["threshold"] == 0.3
    assert hashlib.sha256(open(ckpt, "rb").read()).hexdigest() == before
    assert [p.name for p in tmp_path.iterdir()] == ["m.pt"]  # no temporary left


def test_empty_batch_is_a_clear_error(trained):
    m = load_script(trained["monitor"])
    with pytest.raises(Exception, match=r"raw: empty batch \(0 windows\)"):
        m(torch.zeros(0, 10, 11))


#: One bad value in the last step of a valid window: (channel index, value, the channel's
#: name in the message, or None for a range).
BAD_INPUTS = [(0, float("nan"), "x"), (1, float("inf"), "y"), (2, -float("inf"), "theta"),
              (3, 2e6, "v"), (4, float("nan"), "omega"), (6, -0.5, None)]
#: Values the rules accept as no echo (the maximum range): NaN, +inf, far beyond it.
NO_ECHO = [float("nan"), float("inf"), 1e9]


@pytest.fixture(scope="module")
def entry_points(trained, portable):
    """Every way a monitor scores a window, each a function of one ``(w, C)`` window that
    returns ``(probability, alert)`` or raises: the scripted module (batch and push), the
    unscripted module, ONNX, ``torch.export``, the streaming monitor, and the lockstep
    loop's batch statistics scored as it scores them."""
    from navfail.monitor import formats
    from navfail.monitor.incremental import extractor_settings
    from navfail.monitor.inputs import fail_safe_array
    from navfail.monitor.streaming import StreamingMonitor
    from navfail.training.export import build_monitor, load_checkpoint
    from study.closed_loop.batch_features import BatchWindowStatistics

    ts = load_script(trained["monitor"])
    py = build_monitor(load_checkpoint(trained["ckpt"]))
    sess, _ = formats.onnx_session(portable["onnx"])
    program, _ = formats.load_program(portable["export"])

    def batch(m):
        def score(win):
            with torch.no_grad():
                p, a = m(torch.from_numpy(win[None].astype(np.float32)))
            return float(p[0]), bool(a[0])
        return score

    def pushed(win):
        ts.reset()
        for step in win:
            p, a, _ = ts.push(torch.from_numpy(step.astype(np.float32)))
        return p, a

    def onnx(win):
        p, a = sess.run(None, {"raw": win[None].astype(np.float32)})
        return float(p[0]), bool(a[0])

    def streaming(win):
        s = StreamingMonitor(ts)
        for step in win:
            out = s.push(step.tolist())
        return out.probability, out.alert

    def lockstep(win):
        stats = BatchWindowStatistics(1, **extractor_settings(ts))
        for step in win:
            stats.push(stats.clean(step[None]))
        x = torch.from_numpy(stats.features().astype(np.float32))
        with torch.no_grad():
            p = torch.sigmoid(ts.net(torch.addcmul(ts.feature_shift, x, ts.feature_scale)))
        p = float(fail_safe_array(p.numpy().astype(np.float64))[0])
        return p, p >= float(ts.threshold)

    return {"torchscript": batch(ts), "torchscript push": pushed, "python": batch(py),
            "onnx": onnx, "export": batch(program), "streaming": streaming,
            "lockstep": lockstep}


RAISING = ("torchscript", "torchscript push", "python", "streaming", "lockstep")


@pytest.mark.parametrize(("channel", "value", "name"), BAD_INPUTS,
                         ids=[f"{n or 'range'}={v}" for _, v, n in BAD_INPUTS])
def test_every_entry_point_applies_the_same_input_rules(entry_points, test_fold, channel,
                                                        value, name):
    """The input rules of navfail.monitor.inputs through every entry point: the same
    message where a scorer can raise, the fail-safe alert (probability 1) where it
    cannot, never NaN and silence."""
    from navfail.monitor.inputs import motion_error, range_error

    win = test_fold[0].astype(np.float64).copy()
    win[-1, channel] = value
    expected = motion_error(name, value) if name is not None else range_error()
    for where, score in entry_points.items():
        if where in RAISING:
            with pytest.raises(Exception) as e:
                score(win)
            assert expected in str(e.value), (where, str(e.value)[-300:])
        else:
            assert score(win) == (1.0, True), where


@pytest.mark.parametrize("value", NO_ECHO)
def test_every_entry_point_reads_no_echo_as_the_maximum_range(entry_points, test_fold,
                                                             value):
    win = test_fold[0].astype(np.float64).copy()
    at_max = win.copy()
    win[-1, 6], at_max[-1, 6] = value, 5.0
    for where, score in entry_points.items():
        p, a = score(win)
        q, b = score(at_max)
        assert abs(p - q) <= 1e-5 and a == b and 0.0 <= p <= 1.0, where


def test_a_checkpoint_without_the_whole_monitor_record_is_refused_by_field(trained, tmp_path):
    """Export, streaming and replay read the monitor record with no defaults: a record
    missing a field (an older navfail's checkpoint) is refused, naming the field."""
    from navfail.checks import ConfigError
    from navfail.training.export import export_monitor

    ck = torch.load(trained["ckpt"], map_location="cpu", weights_only=True)
    del ck["navfail"]["horizon"]
    old = tmp_path / "old.ckpt"
    torch.save(ck, old)
    with pytest.raises(ConfigError, match=r"old.ckpt: the monitor record lacks \['horizon'\]"):
        export_monitor(old, tmp_path / "m.pt")
    ck["navfail"]["horizon"] = 50
    del ck["navfail"]["scalers"]
    torch.save(ck, old)
    with pytest.raises(ConfigError, match="no fold scalers"):
        export_monitor(old, tmp_path / "m.pt")
    assert not (tmp_path / "m.pt").exists()


@pytest.mark.slow  # in .ci/run (make test-all), not make test: a second interpreter
def test_an_onnx_export_is_quiet_where_nothing_is_wrong(trained, tmp_path):
    """torch's exporter warns once per process per torchvision operator when torchvision
    is not installed (a monitor uses none); navfail's export keeps them out of the
    console (a fresh interpreter: the warnings come once per process)."""
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "export.py"),
                        f"ckpt={trained['ckpt']}", f"out={tmp_path / 'm.monitor.onnx'}",
                        "format=onnx", f"hydra.run.dir={tmp_path}/run"],
                       capture_output=True, text=True, env=trained["env"], cwd=ROOT,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "torchvision" not in r.stdout + r.stderr, r.stderr[-2000:]
