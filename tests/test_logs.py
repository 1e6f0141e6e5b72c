"""Episode logs (Parquet) and ROS bags: the simulator as a producer, exact round trips,
bad logs refused by name, bag import against the simulator's channels and labels,
training on logs and bags, and replay (sweeps over a log: study/tests/test_engines.py)."""

import csv
import json
import math

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import torch

from navfail.checks import ConfigError
from navfail.data import bags, logs, sim_recordings
from navfail.data.simulated import build_sim_table
from navfail.sim import simulate
from tests.conftest import ROOT, script_in_process, train_in_process

TOPICS = {"odom": "/odom", "scan": "/scan", "cmd": "/cmd_vel", "clearance": "/clearance",
          "contact": "/bumper", "path": "/plan"}
SMALL = ["data.windows.n_normal=1500", "model=lr", "model.max_epochs=5"]


@pytest.fixture(scope="module")
def imported(sim, tmp_path_factory):
    """The 40 simulated episodes through one MCAP bag (odometry 20 Hz, scans 10 Hz, stamp
    jitter +-2 ms) and back."""
    cfg, ep = sim
    d = tmp_path_factory.mktemp("bag")
    sim_recordings.write_bag(ep, cfg, d / "run", "mcap")
    log = bags.import_bags(d / "run", bags.BagImport.from_dict({"topics": TOPICS}))
    out = d / "imported.parquet"
    logs.write_log(out, log)
    return log, out


def _compare_tables(a, b, exact=True):
    for f in ("features", "raw", "target", "cost", "severity", "V", "U_raw", "P", "group",
              "order"):
        x, y = getattr(a, f), getattr(b, f)
        assert x.shape == y.shape, f
        if exact:
            assert np.array_equal(x, y), f
        else:
            assert np.allclose(x, y, rtol=1e-4, atol=2e-4), f


def test_simulated_log_round_trip_gives_the_same_table(sim, exported):
    cfg, ep = sim
    log = logs.read_log(exported)
    assert log.n_episodes == ep.n_episodes and log.n_ticks == ep.n_steps
    assert (log.columns["severity"] == logs.label_log(log, logs.Labels())).all()
    _compare_tables(build_sim_table(ep, cfg, n_normal=3000, seed=0),
                    logs.build_log_table(log, n_normal=3000, seed=0))


def test_episodes_with_their_own_missions_share_the_monitor_frame(sim):
    """Moving each episode by its own rigid motion (and its mission with it) changes no
    feature beyond float32 rounding and no label: the features read the pose only
    relative to the start-goal line and the goal."""
    cfg, ep = sim
    log = sim_recordings.log_from_episodes(ep, cfg)
    moved = sim_recordings.log_from_episodes(ep, cfg)
    rng = np.random.default_rng(0)
    missions = []
    for k in range(log.n_episodes):
        a, tx, ty = rng.uniform(-math.pi, math.pi), *rng.uniform(-50, 50, 2)
        c, s = math.cos(a), math.sin(a)
        rows = log.episode_rows(k)
        x, y = log.columns["x"][rows], log.columns["y"][rows]
        moved.columns["x"][rows] = c * x - s * y + tx
        moved.columns["y"][rows] = s * x + c * y + ty
        th = log.columns["theta"][rows] + a
        moved.columns["theta"][rows] = np.arctan2(np.sin(th), np.cos(th))
        m = log.missions[k]
        missions.append(logs.Mission(*((c * p[0] - s * p[1] + tx, s * p[0] + c * p[1] + ty)
                                       for p in (m.start, m.goal))))
    moved.missions = missions
    assert (logs.label_log(moved, logs.Labels())
            == logs.label_log(log, logs.Labels())).mean() >= 0.999
    a = logs.build_log_table(log, n_normal=2000, seed=0)
    b = logs.build_log_table(moved, n_normal=2000, seed=0)
    assert np.allclose(a.features, b.features, rtol=1e-3, atol=2e-3)
    assert np.array_equal(a.target, b.target)


def test_training_on_the_exported_log_equals_training_on_the_simulation(exported, tmp_path):
    a = train_in_process(["data.n_episodes=40", *SMALL, "fold=0"], tmp_path / "sim")
    b = train_in_process(["data=logs", f"data.path={exported}", *SMALL, "fold=0"],
                         tmp_path / "log")
    ma, mb = a["folds"][0], b["folds"][0]
    for k in ("accuracy", "precision", "recall", "f1", "auroc", "hsr", "cdr", "cw_f1", "fpr",
              "missed_cost", "collision_recall", "n_test"):
        assert ma[k] == pytest.approx(mb[k], abs=1e-6, nan_ok=True), k


def _rewrite(src, dst, edit=None, meta=None):
    """Copy a log file with ``edit(table) -> table`` applied (metadata kept or replaced)."""
    t = pq.read_table(src)
    md = t.schema.metadata
    if edit is not None:
        t = edit(t)
    if meta is not None:
        md = {logs.META_KEY: json.dumps(meta).encode()} if meta else None
    pq.write_table(t.replace_schema_metadata(md), dst)
    return dst


def _set(t, name, fn):
    a = t.column(name).to_numpy().copy()
    fn(a)
    return t.set_column(t.column_names.index(name), name, pa.array(a))


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.drop_columns(["omega"]), r"missing required columns \['omega'\]"),
    (lambda t: _set(t, "t", lambda a: a.__setitem__(5, a[4])), r"episode 0, column 't': "
     "duplicate time"),
    (lambda t: _set(t, "t", lambda a: a.__setitem__(5, a[3])), "decreasing time"),
    (lambda t: _set(t, "t", lambda a: a.__setitem__(slice(5, None), a[5:] + 0.05)),
     r"tick 5 comes 0\.1500 s after"),
    (lambda t: _set(t, "x", lambda a: a.__setitem__(7, np.nan)), r"column 'x': nan at tick 7"),
    (lambda t: _set(t, "r2", lambda a: a.__setitem__(3, -0.5)),
     r"column 'r2': -0\.5 at tick 3.*must be >= 0"),
    (lambda t: t.set_column(t.column_names.index("v"), "v",
                            pa.array([str(x) for x in t.column("v").to_pylist()])),
     r"column 'v' must be numeric, got string"),
    (lambda t: t.set_column(t.column_names.index("y"), "y",
                            pa.array([None if i == 600 else x for i, x in
                                      enumerate(t.column("y").to_pylist())])),
     r"episode 1, column 'y': empty \(null\) value in file row 600"),
])
def test_bad_logs_are_refused_naming_file_episode_and_column(exported, tmp_path, edit,
                                                             message):
    bad = _rewrite(exported, tmp_path / "bad.parquet", edit)
    with pytest.raises(logs.LogError, match=message) as e:
        logs.read_log(bad)
    assert "bad.parquet" in str(e.value)


def test_foreign_truncated_and_clashing_files_are_refused(exported, tmp_path):
    plain = _rewrite(exported, tmp_path / "plain.parquet", meta={})
    with pytest.raises(logs.LogError, match="no 'navfail' metadata"):
        logs.read_log(plain)
    cut = tmp_path / "cut.parquet"
    cut.write_bytes(exported.read_bytes()[:5000])
    with pytest.raises(logs.LogError, match="not a readable Parquet file"):
        logs.read_log(cut)
    folder = tmp_path / "two"
    folder.mkdir()
    for name in ("a", "b"):
        (folder / f"{name}.parquet").write_bytes(exported.read_bytes())
    with pytest.raises(logs.LogError, match="episode 0 also appears in"):
        logs.read_log(folder)
    (tmp_path / "none").mkdir()
    with pytest.raises(logs.LogError, match=r"holds no \.parquet files"):
        logs.read_log(tmp_path / "none")
    short = logs.read_log(exported)
    with pytest.raises(logs.LogError, match="fewer than one window and its horizon"):
        logs.build_log_table(short.subset([0]), window=10, horizon=1000)


def test_a_refused_write_leaves_nothing_behind(sim, exported, tmp_path):
    cfg, ep = sim
    log = sim_recordings.log_from_episodes(ep, cfg)
    log.columns["y"][3] = np.inf
    out = tmp_path / "x.parquet"
    with pytest.raises(logs.LogError, match="column 'y'"):
        logs.write_log(out, log)
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(FileExistsError):
        logs.write_log(exported, logs.read_log(exported))


@pytest.mark.parametrize("storage", ["sqlite3", "mcap", "ros1"])
def test_bag_import_reproduces_the_simulated_channels_and_labels(sim, tmp_path, storage):
    """Odometry at 20 Hz and scans at 10 Hz with +-2 ms stamp jitter, 72-ray scans with
    dropouts, junk and out-of-range returns in each beam's sector, three episodes in one
    bag 5 s apart: the import recovers each tick within the documented resampling error
    (docs/logs.md) and the same labels on at least 99 % of ticks."""
    cfg, _ = sim
    three = simulate(cfg, 0, np.arange(3))
    path = tmp_path / ("run.bag" if storage == "ros1" else "run")
    sim_recordings.write_bag(three, cfg, path, storage)
    log = bags.import_bags(path, bags.BagImport.from_dict({"topics": TOPICS}))
    ref = sim_recordings.log_from_episodes(three, cfg)
    assert log.ids == ["run/0", "run/1", "run/2"]
    assert log.lengths.tolist() == ref.lengths.tolist()
    err = {c: np.abs(log.columns[c] - ref.columns[c]) for c in ("x", "y", "v", "omega")}
    err["theta"] = np.abs(np.angle(np.exp(1j * (log.columns["theta"]
                                                - ref.columns["theta"]))))
    limits = {"x": 0.005, "y": 0.005, "theta": 0.01, "v": 0.01, "omega": 0.03}
    for c, lim in limits.items():
        assert err[c].max() <= lim, (c, err[c].max())
    from navfail.monitor.inputs import clean_ranges

    ranges = clean_ranges(log.readings, log.max_range)
    assert np.allclose(ranges, ref.readings, atol=1e-6)
    assert np.array_equal(log.columns["clearance"], ref.columns["clearance"].astype(np.float32))
    assert (log.columns["severity"] == ref.columns["severity"]).mean() >= 0.99
    assert (log.columns["contact"] == ref.columns["contact"]).all()
    # a command is held from its latest message: the tick's own or the one before
    prev = np.concatenate([[0.0], ref.columns["v_cmd"][:-1]])
    v_cmd = log.columns["v_cmd"]
    assert (np.isclose(v_cmd, ref.columns["v_cmd"], atol=1e-6)
            | np.isclose(v_cmd, prev, atol=1e-6)).all()
    m = log.missions[0]
    assert m.start == tuple(cfg.world.start) and m.goal == tuple(cfg.world.goal)


def test_a_folder_of_bags_and_bad_bags(sim, tmp_path):
    cfg, _ = sim
    for k, storage in enumerate(("sqlite3", "mcap")):
        sim_recordings.write_bag(simulate(cfg, 0, np.array([k])), cfg, tmp_path / "bags" / f"b{k}",
                       storage)
    settings = bags.BagImport.from_dict({"topics": TOPICS})
    log = bags.import_bags(tmp_path / "bags", settings)
    assert log.ids == ["b0", "b1"]
    # one bag per worker process: the same log, byte for byte once written
    parallel = bags.import_bags(tmp_path / "bags", settings, workers=2)
    logs.write_log(tmp_path / "serial.parquet", log)
    logs.write_log(tmp_path / "parallel.parquet", parallel)
    assert (tmp_path / "serial.parquet").read_bytes() == (
        tmp_path / "parallel.parquet").read_bytes()
    with pytest.raises(logs.LogError, match=r"no topic '/odometry' \(topics.odom\)"):
        bags.import_bags(tmp_path / "bags" / "b0",
                         bags.BagImport.from_dict({"topics": {**TOPICS, "odom": "/odometry"}}))
    with pytest.raises(logs.LogError, match=r"'/scan' \(topics.cmd\) is "
                       r"sensor_msgs/msg/LaserScan; expected geometry_msgs/msg/Twist"):
        bags.import_bags(tmp_path / "bags" / "b0",
                         bags.BagImport.from_dict({"topics": {**TOPICS, "cmd": "/scan"}}))
    with pytest.raises(ConfigError, match="is not a bag"):
        bags.import_bags(ROOT / "README.md", settings)
    (tmp_path / "empty").mkdir()
    with pytest.raises(ConfigError, match="neither a bag nor a folder of bags"):
        bags.import_bags(tmp_path / "empty", settings)
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "metadata.yaml").write_text("not: [a bag")
    with pytest.raises(logs.LogError, match="cannot read the bag"):
        bags.import_bags(broken, settings)
    with pytest.raises(ConfigError, match=r"topics\.scan: required"):
        bags.BagImport.from_dict({"topics": {"odom": "/odom"}})
    with pytest.raises(ConfigError, match=r"topics\.lidar: unknown"):
        bags.BagImport.from_dict({"topics": {**TOPICS, "lidar": "/x"}})


@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_training_on_the_imported_bag_matches_the_simulated_episodes(exported, imported,
                                                                      tmp_path):
    """The bag's log (beams only: a bag carries no clearance reading) against the same
    episodes straight from the simulator with the same channels: every metric within
    fold noise (two standard deviations over the five folds, and 0.05)."""
    _, bag_log = imported
    a = train_in_process(["data=logs", f"data.path={exported}",
                          "data.clearance_channel=false", *SMALL], tmp_path / "sim")
    b = train_in_process(["data=logs", f"data.path={bag_log}", *SMALL], tmp_path / "bag")
    for k in ("auroc", "hsr", "fpr", "cw_f1"):
        sa, sb = a["aggregate"][k], b["aggregate"][k]
        assert abs(sa["mean"] - sb["mean"]) <= max(2 * max(sa["std"], sb["std"]), 0.05), k


@pytest.fixture(scope="module")
def log_monitor(exported, tmp_path_factory):
    from navfail.training.export import export_monitor

    out = tmp_path_factory.mktemp("mon")
    # beams only (no clearance reading), so it runs on bag logs too
    res = train_in_process(["data=logs", f"data.path={exported}",
                            "data.clearance_channel=false", *SMALL, "fold=0"], out / "run")
    ckpt = res["folds"][0]["checkpoint"]
    return export_monitor(ckpt, out / "log.monitor.pt")


def test_replay_equals_the_monitors_batch_call(log_monitor, exported):
    from navfail.monitor.meta import MonitorMeta
    from navfail.monitor.module import load_script
    from navfail.replay import monitor_rows, replay_log

    monitor = load_script(log_monitor)
    log = logs.read_log(exported).subset(list(range(5)))
    rep = replay_log(monitor, log)
    meta = MonitorMeta.from_dict(json.loads(monitor.metadata))
    for k in range(log.n_episodes):
        rows = log.episode_rows(k)
        steps = monitor_rows(meta, log, k).astype(np.float32)
        win = np.lib.stride_tricks.sliding_window_view(steps, 10, axis=0).transpose(0, 2, 1)
        with torch.no_grad():
            p, _ = monitor(torch.from_numpy(win.copy()))
        got = rep.probability[rows]
        assert np.isnan(got[:9]).all() and rep.ready[rows][9:].all()
        assert np.abs(got[9:] - p.numpy()).max() <= 1e-5
    assert rep.target.any() and rep.alert.any()
    # the labels follow the given rule, not a stored severity column
    log.columns["severity"][:] = 0
    again = replay_log(monitor, log)
    assert np.array_equal(again.severity, logs.label_log(log, logs.Labels()))
    assert again.severity.any()
    wide = replay_log(monitor, log, logs.Labels(near_miss_m=1.5))
    assert (wide.severity >= 2).sum() > (again.severity >= 2).sum()
    other = logs.read_log(exported).subset([0])
    other.readings = other.readings[:, :4]
    other.beam_angles_deg = other.beam_angles_deg[:4]
    with pytest.raises(ConfigError, match="4 range readings per tick, the monitor "
                       "reads 5"):
        replay_log(monitor, other)


@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_import_and_replay_scripts(log_monitor, imported, sim, tmp_path, script_env, capsys,
                                   monkeypatch):
    cfg, _ = sim
    bag = tmp_path / "one"
    sim_recordings.write_bag(simulate(cfg, 3, np.arange(2)), cfg, bag, "sqlite3")
    out = tmp_path / "one.parquet"
    topics = [f"bag.topics.{k}={v}" for k, v in TOPICS.items()]
    code, stdout, err = script_in_process("import_bag", [f"bags={bag}", f"out={out}",
                                                        *topics], capsys, monkeypatch,
                                          script_env)
    assert code == 0, err
    assert "2 episode(s)" in stdout and out.exists()
    assert "severity" in pq.read_schema(out).names
    # the label source in one line: every topic the labels read is named
    assert f"near-miss and collision from the clearance topic {TOPICS['clearance']}" in stdout
    code, stdout, _ = script_in_process("import_bag", [f"bags={bag}", f"out={tmp_path}/b.parquet",
                                                       "bag.topics.odom=/odom"],
                                        capsys, monkeypatch, script_env)
    assert code == 0 and "from the ranges (no clearance topic)" in stdout
    assert "goal from the last pose (no goal or path topic)" in stdout
    code, _, err = script_in_process("replay", [f"monitor={log_monitor}", f"log={out}",
                                                f"hydra.run.dir={tmp_path / 'replay'}"],
                                     capsys, monkeypatch, script_env)
    assert code == 0, err
    with open(tmp_path / "replay" / "alerts.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == logs.read_log(out).n_ticks
    assert {"episode", "t", "probability", "alert", "severity", "target"} <= set(rows[0])
    assert sorted(p.name for p in (tmp_path / "replay" / "figures").iterdir()) == \
        ["one_0.png", "one_1.png"]
    # the alerts as a ROS 2 bag (MCAP), read back with rosbags: one risk and one alert
    # message per scored tick, stamped with the log's times
    from rosbags.highlevel import AnyReader

    scored = [r for r in rows if r["ready"] == "1"]
    with AnyReader([tmp_path / "replay" / "alerts"]) as reader:
        got = {"/navfail/risk": [], "/navfail/alert": []}
        for con, stamp, raw in reader.messages():
            got[con.topic].append((stamp, reader.deserialize(raw, con.msgtype).data))
    assert (tmp_path / "replay" / "alerts" / "alerts.mcap").exists()
    assert len(got["/navfail/risk"]) == len(got["/navfail/alert"]) == len(scored)
    assert [round(s / 1e9, 6) for s, _ in got["/navfail/risk"]] == \
        [round(float(r["t"]), 6) for r in scored]
    assert np.allclose([v for _, v in got["/navfail/risk"]],
                       [float(r["probability"]) for r in scored], atol=1e-6)
    assert [v for _, v in got["/navfail/alert"]] == [r["alert"] == "1" for r in scored]
    # straight from the bag (in this process), and with a beam layout the monitor does
    # not read
    code, _, err = script_in_process("replay", [f"monitor={log_monitor}", f"log={bag}",
                                                "bag=simulated",
                                                f"hydra.run.dir={tmp_path / 'r2'}"],
                                     capsys, monkeypatch, script_env)
    assert code == 0, err
    assert (tmp_path / "r2" / "alerts.csv").read_text() == \
        (tmp_path / "replay" / "alerts.csv").read_text()
    code, _, err = script_in_process("replay", [f"monitor={log_monitor}", f"log={bag}",
                                                *topics, "bag.beam_angles_deg=[-90,0,90]",
                                                f"hydra.run.dir={tmp_path / 'r3'}"],
                                     capsys, monkeypatch, script_env)
    assert code == 2 and "3 range readings per tick, the monitor reads 5" in err


@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_reproduce_analysis_on_logs(exported, tmp_path, script_env, python, capsys,
                                    monkeypatch):
    """``analysis=logs``: the models x weightings table with the trivial rows and the
    guarantee check on the log's episodes; without a path it is refused by name (and
    ``all`` skips it); a rewritten file under the same path gets a new store key."""
    from study.reproduce import analysis_key

    base = [python, str(ROOT / "scripts/reproduce.py"), "profile=quick", "analysis=logs",
            "analyses.logs.models=[lr]", "analyses.logs.guarantees.n_splits=20",
            f"hydra.run.dir={tmp_path / 'rep'}"]
    code, _, err = script_in_process("reproduce", [*base[2:], f"data.logs.path={exported}"],
                                     capsys, monkeypatch, script_env)
    assert code == 0, err[-2000:]
    report = (tmp_path / "rep" / "REPRODUCTION.md").read_text()
    assert "## 19. Your own episode logs" in report and "trivial: all positive" in report
    with open(tmp_path / "rep" / "tables" / "logs__models.csv") as f:
        rows = list(csv.DictReader(f))
    assert {r["row"] for r in rows} >= {f"model=lr; weighting={w}" for w in (
        "class_balanced", "fixed", "dynamic", "adaptive")}
    code, _, err = script_in_process("reproduce", base[2:], capsys, monkeypatch, script_env)
    assert code == 2 and "data.logs.path: analysis logs reads your" in err
    cfg = {"data": {"sim": {}, "logs": {"path": str(tmp_path / "a.parquet")}},
           "models": {}, "seed": 0, "n_folds": 5, "analyses": {"logs": {}}}
    (tmp_path / "a.parquet").write_bytes(exported.read_bytes())
    k1, other1 = analysis_key(cfg, "logs"), analysis_key(cfg, "models")
    (tmp_path / "a.parquet").write_bytes(exported.read_bytes() + b"\0")
    assert analysis_key(cfg, "logs") != k1
    assert analysis_key(cfg, "models") == other1  # the logs never enter other analyses


def test_a_bag_replay_names_settings_that_differ_from_the_training_import(imported, capsys):
    """The import's settings travel with the log (and so into a monitor's record); a bag
    replayed with other topics says which, instead of labelling by other sources in
    silence."""
    from navfail.data.logs.tables import build_log_table
    from navfail.replay import log_parts

    log, out = imported
    settings = bags.BagImport.from_dict({"topics": TOPICS})
    back = logs.read_log(out)
    assert back.bag_import == log.bag_import == settings.to_record()
    assert build_log_table(back, n_normal=200).info["bag_import"] == \
        settings.to_record()
    bag = out.parent / "run"
    log_parts(bag, settings, logs.Labels(), back.bag_import)
    err = capsys.readouterr().err
    assert "warning" not in err
    log_parts(bag, bags.BagImport(), logs.Labels(), back.bag_import)
    out_, err = capsys.readouterr()
    assert "labels: near-miss and collision from the ranges (no clearance topic)" in out_
    assert "bag.topics.clearance: none here, '/clearance' at the training log's import" in err
    assert "bag.topics.contact: none here, '/bumper'" in err


def test_a_malformed_import_record_is_named(imported, tmp_path):
    import pyarrow.parquet as pq

    _, out = imported
    table = pq.read_table(out)
    meta = json.loads(table.schema.metadata[logs.META_KEY])
    meta["bag_import"] = "topics"
    path = tmp_path / "odd.parquet"
    pq.write_table(table.replace_schema_metadata({logs.META_KEY: json.dumps(meta)}), path)
    with pytest.raises(logs.LogError, match=r"odd\.parquet: metadata bag_import must be a "
                       r"mapping"):
        logs.read_log(path)
