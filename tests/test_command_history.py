"""The command channels and the long history: the extractor against its NumPy twin, the
windows (a history from before the episode repeats its first step), every monitor path
on the padded windows, the input rules on the commands, and logs that carry (or lack)
their commands."""

import json

import numpy as np
import pytest
import torch

from navfail.checks import ConfigError
from navfail.features import (
    COMMAND_FEATURES,
    FEATURE_NAMES,
    HISTORY_FEATURES,
    FeatureExtractor,
    extended_features,
    feature_names,
)

CHANNELS = ("x", "y", "theta", "v", "omega", "r0", "r1", "r2", "r3", "r4", "clearance",
            "cmd_v", "cmd_omega")


def _padded(steps: np.ndarray, history: int, window: int = 10) -> np.ndarray:
    """Every window of a stream from its ``window``-th step on, ``history`` steps long, the
    first step repeated before the stream's start (what the monitors buffer)."""
    pad = np.concatenate([np.repeat(steps[:1], history - 1, axis=0), steps])
    full = np.lib.stride_tricks.sliding_window_view(pad, history, axis=0).transpose(0, 2, 1)
    return np.ascontiguousarray(full[window - 1:])


def _stream(n_episodes: int = 2, seed: int = 4) -> np.ndarray:
    """Simulated steps with the clearance and the commands sent, episodes back to back."""
    from navfail.sim import SimConfig, simulate
    from navfail.windows import sent_commands

    ep = simulate(SimConfig.from_dict({"n_episodes": n_episodes}), seed)
    return np.concatenate([np.stack([ep.x, ep.y, ep.theta, ep.v, ep.omega], 1),
                           ep.readings, ep.clearance[:, None], sent_commands(ep)],
                          1).astype(np.float32)


def test_the_extractor_and_its_numpy_twin_agree_and_the_21_stay_as_they_were():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(64, 50, 13)).astype(np.float32)
    x[:, :, 5:11] = np.abs(x[:, :, 5:11]) + 0.3
    x[:, :, 0:2] = np.cumsum(x[:, :, 0:2] * 0.05, axis=1) + 5.0
    x[:, :, 2] = np.cumsum(x[:, :, 2] * 0.8, axis=1)  # headings that wrap
    fx = FeatureExtractor(clearance=True, command=True, history=50)
    assert fx.names() == feature_names(True, 50) == (*FEATURE_NAMES, *COMMAND_FEATURES,
                                                     *HISTORY_FEATURES)
    got = fx(torch.from_numpy(x)).numpy()
    assert got.shape == (64, 30) and fx.n_features == 30 and fx.steps == 50
    ref = extended_features(x, (fx.gx, fx.gy), fx.dt, 10, True, 50)
    assert np.abs(got[:, 21:] - ref).max() <= 1e-4
    base = FeatureExtractor(clearance=True)(torch.from_numpy(x[:, -10:, :11])).numpy()
    assert np.array_equal(got[:, :21], base)
    from navfail.monitor.module import script

    assert np.array_equal(script(fx)(torch.from_numpy(x)).numpy(), got)
    # the command features of a base that stands still under a 1 m/s command
    still = np.zeros((1, 10, 12), np.float32)
    still[0, :, 10] = 1.0
    f = FeatureExtractor(command=True)(torch.from_numpy(still)).numpy()[0, 21:]
    assert f.tolist() == [1.0, 0.0, 1.0, 1.0, 0.0, 0.0]
    # the delay that explains the speed: v follows the command three ticks late
    cmd = rng.normal(size=20)
    w = np.zeros((1, 20, 12), np.float32)
    w[0, :, 10] = cmd
    w[0, 3:, 3] = cmd[:-3]
    lag = FeatureExtractor(command=True, window=20)(torch.from_numpy(w)).numpy()[0, -1]
    assert lag == pytest.approx(0.3)
    # features of the old configuration keep its record: no new keys
    assert FeatureExtractor().config().keys() == {"start", "goal", "dt", "max_range",
                                                  "front_sensor", "n_sensors", "window",
                                                  "clearance"}


@pytest.mark.parametrize("history", [5, 9])
def test_a_history_shorter_than_the_window_is_refused(history):
    from navfail.windows import WindowConfig

    with pytest.raises(ConfigError, match=r"history: must be 0 .* at least the window"):
        FeatureExtractor(history=history)
    with pytest.raises(ConfigError, match=r"data\.windows\.history"):
        WindowConfig.from_dict({"history": history})


def test_history_windows_end_where_the_windows_end_and_repeat_the_first_step():
    from navfail.data.simulated import label_episodes
    from navfail.sim import SimConfig, simulate
    from navfail.windows import make_windows, sent_commands

    cfg = SimConfig.from_dict({"n_episodes": 4})
    ep = simulate(cfg, 0)
    lv = label_episodes(ep, cfg)
    cmd = sent_commands(ep)
    starts = ep.offsets[:-1]
    assert (cmd[starts] == 0).all()
    inside = np.setdiff1d(np.arange(ep.n_steps), starts)
    assert np.array_equal(cmd[inside, 0], ep.v_cmd[inside - 1])
    assert np.array_equal(cmd[inside, 1], ep.omega_cmd[inside - 1])
    ws = make_windows(ep, lv, clearance=True)
    wl = make_windows(ep, lv, clearance=True, commands=cmd, history=50)
    for f in ("target", "severity", "cost", "episode", "end_row", "V", "U_raw", "P"):
        assert np.array_equal(getattr(ws, f), getattr(wl, f)), f
    assert wl.raw.shape == (len(ws), 50, 13)
    assert np.array_equal(wl.raw[:, -10:, :11], ws.raw)
    assert np.array_equal(wl.raw[:, -1, 11:], cmd[wl.end_row])
    first = wl.end_row == starts[wl.episode] + 9  # each episode's first window
    assert first.sum() == 4
    assert (wl.raw[first, :41] == wl.raw[first, 40:41]).all()  # 40 copies of step 0
    with pytest.raises(ConfigError, match="commands: need"):
        make_windows(ep, lv, commands=cmd[:-1])


@pytest.mark.parametrize("arch", ["lr", "mlp", "conv1d"])
def test_every_monitor_path_scores_the_padded_windows(arch):
    """The scripted monitor (batch and push), the streaming monitor (incremental features
    and a NumPy network, or the raw ring) and the portable graph give one probability per
    tick from the 10th step on, on the history the training windows hold."""
    from navfail.models.networks import build_net
    from navfail.monitor.formats import PortableMonitor
    from navfail.monitor.meta import MonitorMeta
    from navfail.monitor.module import Monitor, script
    from navfail.monitor.streaming import StreamingMonitor

    torch.manual_seed(0)
    fx = FeatureExtractor(clearance=True, command=True, history=50)
    net = build_net(arch, n_features=30, n_channels=13).eval()
    meta = MonitorMeta(
        channels=CHANNELS, channel_units=("m",) * 13, window=50, horizon=50,
        feature_names=fx.names(), feature_config=fx.config(), model=arch, arch=arch,
        weighting={"scheme": "none", "params": {}}, data="hand-made", data_fingerprint=None,
        fold=0, seed=0, n_folds=5, protocol="group_kfold", threshold=0.5, sensing="paper",
        layouts=None, beam_angles_deg=(-90.0, -45.0, 0.0, 45.0, 90.0), metrics=None,
        calibration=None)
    eager = Monitor(fx, net, arch == "conv1d", torch.randn(30), torch.rand(30) + 0.5,
                    torch.randn(13), torch.rand(13) + 0.5, 0.5, 50, json.dumps(meta.to_dict()))
    m = script(eager)
    steps = _stream()[:300]
    p, _ = m(torch.from_numpy(_padded(steps, 50)))
    pushed = [m.push(torch.from_numpy(s)) for s in steps]
    assert [r for _, _, r in pushed] == [False] * 9 + [True] * 291
    assert np.abs(np.array([q for q, _, _ in pushed[9:]]) - p.numpy()).max() <= 1e-5
    sm = StreamingMonitor(m)
    assert sm.steps_needed() == 10
    outs = [sm.push(s) for s in steps]
    assert [o.ready for o in outs] == [False] * 9 + [True] * 291
    assert np.abs(np.array([o.probability for o in outs[9:]]) - p.numpy()).max() <= 1e-5
    portable = PortableMonitor(eager).eval()
    with torch.no_grad():
        q, _ = portable(torch.from_numpy(_padded(steps, 50)))
    assert np.abs(q.numpy() - p.numpy()).max() <= 1e-5


def test_the_command_channels_follow_the_motion_rules_in_every_path():
    """A command may be negative (it is no range) but never NaN or infinite: refused by
    name where the path can raise, the fail-safe alert where it cannot."""
    from navfail.monitor.formats import PortableMonitor
    from navfail.monitor.inputs import clean_array, clean_step
    from navfail.monitor.module import Monitor, script

    fx = FeatureExtractor(clearance=True, command=True)
    m = Monitor(fx, torch.nn.Linear(27, 1), False, torch.zeros(27), torch.ones(27),
                torch.zeros(13), torch.ones(13), 0.5, 10)
    row = [1.0, 1.0, 0.5, 0.4, 0.0, 2.0, 3.0, 4.0, 5.0, 5.0, 1.5, 0.4, -0.8]
    assert clean_step(row, 5.0, n_command=2)[-1] == -0.8
    assert clean_array(np.array([row]), 5.0, n_command=2)[0, -1] == np.float32(-0.8)
    sm = script(m)
    sm.push(torch.tensor(row))
    for k, name in ((11, "cmd_v"), (12, "cmd_omega")):
        bad = list(row)
        bad[k] = float("nan")
        with pytest.raises(ConfigError, match=f"command channel '{name}' is NaN"):
            clean_step(bad, 5.0, n_command=2)
        with pytest.raises(ConfigError, match=f"command channel '{name}' is NaN"):
            clean_array(np.array([row, bad]), 5.0, n_command=2)
        with pytest.raises(Exception, match=f"command channel '{name}' is NaN"):
            sm.push(torch.tensor(bad))
    windows = np.tile(np.array(row, np.float32), (3, 10, 1))
    windows[1, 4, 11] = np.inf
    with torch.no_grad():
        p, alert = PortableMonitor(m).eval()(torch.from_numpy(windows))
    assert p[1] == 1.0 and alert[1] and not torch.isnan(p).any()


def test_batched_statistics_give_the_extractors_features_on_the_padded_windows():
    from study.closed_loop.batch_features import BatchWindowStatistics

    steps = _stream(n_episodes=4)
    t = len(steps) // 3
    streams = steps[:3 * t].reshape(3, t, 13)
    fx = FeatureExtractor(clearance=True, command=True, history=50)
    bs = BatchWindowStatistics(3, clearance=True, command=True, history=50)
    got = np.stack([bs.features() for k in range(t) if bs.push(bs.clean(streams[:, k]))], 1)
    for e in range(3):
        full = fx(torch.from_numpy(_padded(streams[e], 50))).numpy()
        assert got[e].shape == full.shape == (t - 9, 30)
        assert (np.abs(got[e] - full) / np.maximum(np.abs(full), 1.0)).max() <= 1e-5
    # a 21-feature monitor in a drive whose rows carry the commands reads its own channels
    plain = BatchWindowStatistics(3, clearance=True)
    for k in range(10):
        plain.push(plain.clean(streams[:, k]))
    ref = FeatureExtractor(clearance=True)(torch.from_numpy(streams[:, :10, :11].copy()))
    assert np.abs(plain.features() - ref.numpy()).max() <= 1e-4


def test_a_log_carries_its_commands_into_the_channels(sim, exported, tmp_path):
    """The simulator's episodes and their Parquet log give the same table with the
    commands and a history; a log without its command columns is refused by name, at
    training and at replay."""
    from navfail.data import logs
    from navfail.data.simulated import build_sim_table

    cfg, ep = sim
    a = build_sim_table(ep, cfg, n_normal=2000, command=True, history=50)
    log = logs.read_log(exported)
    b = logs.build_log_table(log, n_normal=2000, command=True, history=50)
    for f in ("features", "raw", "target", "cost", "group"):
        assert np.array_equal(getattr(a, f), getattr(b, f)), f
    assert a.info["channels"] == b.info["channels"] == list(CHANNELS)
    assert a.feature_names == b.feature_names == feature_names(True, 50)
    del log.columns["omega_cmd"]
    with pytest.raises(ConfigError, match="'v_cmd' and 'omega_cmd' columns .* missing "
                       r"\['omega_cmd'\]"):
        logs.build_log_table(log, command=True)
    with pytest.raises(ConfigError, match=r"history: 5000 steps exceeds the longest"):
        logs.build_log_table(log, history=5000)
    log = logs.read_log(exported)
    log.columns["v_cmd"][int(log.offsets[3]) + 5] = np.nan
    with pytest.raises(ConfigError, match=r"column 'v_cmd' of episode .* not finite"):
        logs.build_log_table(log, command=True)


def test_a_monitor_trained_on_a_logs_commands_replays_it(exported, tmp_path):
    """Train on a log with the commands and a history, export, replay: the replay feeds
    the commands logged a tick before and equals the monitor's batch call on the padded
    windows; a log without the command columns is refused before any tick."""
    from navfail.data import logs
    from navfail.monitor.meta import MonitorMeta
    from navfail.monitor.module import load_script
    from navfail.replay import monitor_rows, replay_log
    from navfail.training.export import export_monitor
    from tests.conftest import train_in_process

    res = train_in_process(["data=logs", f"data.path={exported}", "data.windows.n_normal=1500",
                            "data.windows.command=true", "data.windows.history=50",
                            "model=lr", "model.max_epochs=3", "fold=0"], tmp_path / "run")
    monitor = load_script(export_monitor(res["folds"][0]["checkpoint"], tmp_path / "m.pt"))
    meta = MonitorMeta.from_dict(json.loads(monitor.metadata))
    assert list(meta.channels) == list(CHANNELS) and meta.window == 50
    assert tuple(meta.feature_names) == feature_names(True, 50)
    log = logs.read_log(exported).subset([0, 1])
    rep = replay_log(monitor, log)
    for k in range(2):
        steps = monitor_rows(meta, log, k).astype(np.float32)
        assert steps[0, 11:].tolist() == [0.0, 0.0]
        assert np.array_equal(steps[1:, 11], log.columns["v_cmd"][log.episode_rows(k)][:-1])
        with torch.no_grad():
            p, _ = monitor(torch.from_numpy(_padded(steps, 50)))
        got = rep.probability[log.episode_rows(k)]
        assert np.isnan(got[:9]).all()
        assert np.abs(got[9:] - p.numpy()).max() <= 1e-5
    del log.columns["v_cmd"]
    with pytest.raises(ConfigError, match="reads the commands sent"):
        replay_log(monitor, log)


@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_a_tree_monitor_of_the_commands_and_a_history_exports_and_streams(sim, tmp_path):
    """XGBoost on the 30 features: its ONNX monitor matches the library on the test
    windows and streams them step by step (incremental features, the file's ensemble)."""
    from navfail.data.simulated import build_sim_table
    from navfail.monitor.formats import onnx_session
    from navfail.monitor.streaming import StreamingMonitor
    from navfail.training.export import export_monitor
    from tests.test_tree_monitor import _trained

    cfg, ep = sim
    table = build_sim_table(ep, cfg, n_normal=1500, command=True, history=50)
    res, ckpt = _trained(table, "xgb", tmp_path)
    out = export_monitor(ckpt, tmp_path / "xgb.monitor.onnx", fmt="onnx")
    sess, meta = onnx_session(out)
    assert meta["window"] == 50 and len(meta["feature_names"]) == 30
    windows = table.raw[res.test_idx][:200].astype(np.float32)
    batch = sess.run(None, {"raw": windows})[0]
    assert np.abs(batch - res.proba[:200]).max() <= 1e-5
    stream = StreamingMonitor(out)
    got = []
    for w in windows:  # the window's 50 steps from a fresh start: its own history
        stream.reset()
        for row in w:
            p = stream.push(row)
        got.append(p.probability)
    gap = np.abs(np.array(got) - batch)
    assert np.median(gap) < 1e-6 and (gap > 1e-4).mean() <= 0.02, (gap > 1e-4).sum()


def test_a_history_longer_than_any_episode_is_refused_before_any_work(tmp_path):
    from navfail.data.load import load_table

    with pytest.raises(ConfigError, match=r"data\.windows\.history: 5000 steps exceeds "
                       r"data\.world\.max_steps = 500"):
        load_table({"kind": "sim", "n_episodes": 2, "windows": {"history": 5000}}, 0,
                   tmp_path)
    assert not any(tmp_path.iterdir())
