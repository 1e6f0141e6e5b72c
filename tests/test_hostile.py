"""Hostile input, round two: every list-valued setting, the new surfaces (bag import,
replay, export, launchers, the closed loop) and faults in the middle of work. Each test
would fail on the code before this round."""

from __future__ import annotations

import os
import re

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from navfail.checks import ConfigError
from navfail.data import sim_recordings
from tests.conftest import ROOT, config_dir, script_in_process

JOBS = ("train", "closed_loop", "reproduce", "simulate", "import_bag", "replay")


def _list_settings() -> list[tuple[str, str]]:
    """Every list-valued setting of every job's default config (found, not typed in, so a
    new list setting is covered the day it is added)."""
    os.environ.setdefault("NAVFAIL_ROOT", str(ROOT))

    def walk(c, pre=""):
        for k, v in c.items():
            if isinstance(v, list):
                yield f"{pre}{k}"
            elif isinstance(v, dict):
                yield from walk(v, f"{pre}{k}.")

    out = []
    for job in JOBS:
        with initialize_config_dir(str(config_dir(job)), version_base="1.3"):
            cfg = compose(job)
        c = OmegaConf.to_container(cfg, resolve=False)
        c.pop("hydra", None)
        out += [(job, k) for k in walk(c)]
    return out


LIST_SETTINGS = _list_settings()


def test_every_job_has_list_settings_to_check():
    jobs = {j for j, _ in LIST_SETTINGS}
    assert jobs == set(JOBS) and len(LIST_SETTINGS) >= 40


def _job_main(job: str):
    """``scripts/<job>.py``'s ``main``: called with a config, Hydra runs it as is."""
    import runpy

    return runpy.run_path(str(ROOT / "scripts" / f"{job}.py"), run_name="navfail_test")["main"]


@pytest.mark.parametrize("job", JOBS)
def test_a_string_where_a_list_belongs_is_refused_by_name(job, tmp_path, capsys):
    """``policies=scale`` was read letter by letter (``unknown 's'``); every list setting
    of every job now refuses a string before any work, naming the setting. The job's own
    ``main`` runs on its composed config with one setting replaced (what the command line
    gives it; ``test_a_list_setting_on_the_command_line`` runs the script itself)."""
    import copy

    from hydra.core.hydra_config import HydraConfig
    from omegaconf import open_dict

    required = {"import_bag": ["bags=x", "out=x.parquet"], "replay": ["monitor=x", "log=x"]}
    os.environ.setdefault("NAVFAIL_ROOT", str(ROOT))
    with initialize_config_dir(str(config_dir(job)), version_base="1.3"):
        base = compose(job, overrides=[f"paths.cache_dir={tmp_path / 'cache'}",
                                       *required.get(job, [])], return_hydra_config=True)
    with open_dict(base):
        base.hydra.runtime.output_dir = str(tmp_path)
    main = _job_main(job)
    keys = [k for j, k in LIST_SETTINGS if j == job]
    wrong = []
    HydraConfig.instance().set_config(base)
    try:
        for key in keys:
            cfg = copy.deepcopy(base)
            with open_dict(cfg):
                del cfg["hydra"]  # as Hydra hands a job its config
            OmegaConf.update(cfg, key, "scale", merge=False)
            with pytest.raises(SystemExit) as e:
                main(cfg)
            err = capsys.readouterr().err
            line = err.strip().splitlines()[-1] if err.strip() else ""
            if e.value.code != 2 or "must be a list" not in line or \
                    key.rsplit(".", 1)[-1] not in line:
                wrong.append(f"{key}: exit {e.value.code}, {line or err[-300:]}")
    finally:
        HydraConfig.instance().cfg = None
    assert not wrong, "\n".join(wrong)


def test_a_list_setting_on_the_command_line(tmp_path, capsys, monkeypatch):
    """The reported case, through the script: ``policies=scale``."""
    code, _, err = script_in_process("closed_loop", ["policies=scale",
                                                     f"hydra.run.dir={tmp_path}"],
                                     capsys, monkeypatch,
                                     {"NAVFAIL_CACHE_DIR": str(tmp_path / "cache")})
    assert code == 2
    assert err.strip().splitlines()[-1] == (
        "error: policies: must be a list, e.g. policies=[scale] or [a,b], got 'scale'")


# ------------------------------------------------------------------ shared small objects

DATA = ["data.n_episodes=40", "data.windows.n_normal=800"]


@pytest.fixture(scope="module")
def sim():
    from navfail.sim import SimConfig, simulate

    cfg = SimConfig.from_dict({"n_episodes": 3})
    return cfg, simulate(cfg, 0)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A small LR monitor of the beams only (so it reads bags too), trained in this process
    and exported: its checkpoint, its TorchScript file and the log it came from."""
    from navfail.data import logs
    from navfail.sim import SimConfig, simulate
    from navfail.training.export import export_monitor
    from tests.conftest import train_in_process

    tmp = tmp_path_factory.mktemp("hostile")
    cfg = SimConfig.from_dict({"n_episodes": 24})
    log_path = logs.write_log(tmp / "sim.parquet",
                              sim_recordings.log_from_episodes(simulate(cfg, 0), cfg))
    got = train_in_process(["data=logs", f"data.path={log_path}",
                            "data.clearance_channel=false", "data.windows.n_normal=1500",
                            "model=lr", "model.max_epochs=3", "fold=0", "tensorboard=false",
                            f"paths.cache_dir={tmp / 'cache'}"], tmp / "run")
    ckpt = got["folds"][0]["checkpoint"]
    return {"ckpt": ckpt, "monitor": export_monitor(ckpt, tmp / "m.pt"), "log": log_path,
            "tmp": tmp}


def _bag(sim, path, storage="mcap"):

    cfg, ep = sim
    return sim_recordings.write_bag(ep, cfg, path, storage)


# ------------------------------------------------------------------ the twelve cases


def test_import_into_a_blocked_folder_is_refused_before_importing(sim, tmp_path, capsys,
                                                                 monkeypatch):
    """Was: the whole bag imported, then a raw ``OSError`` traceback."""
    from navfail.data import bags

    bag = _bag(sim, tmp_path / "bag")
    (tmp_path / "a_file").write_text("in the way")

    def imported(*a, **k):
        raise AssertionError("the bag was imported before the target was checked")

    monkeypatch.setattr(bags, "import_bags", imported)
    code, _, err = script_in_process("import_bag", [f"bags={bag}",
                                                    f"out={tmp_path / 'a_file' / 'r.parquet'}",
                                                    f"hydra.run.dir={tmp_path / 'run'}"],
                                     capsys, monkeypatch)
    assert code == 2, err
    assert err.strip().splitlines()[-1] == (
        f"error: out: cannot write {tmp_path / 'a_file' / 'r.parquet'}: "
        f"{tmp_path / 'a_file'} is a file, not a folder")


def _rewrite_bag(src, dst, shift):
    """``src`` copied to ``dst`` (MCAP) with each /odom header stamp moved by
    ``shift(stamp) -> seconds`` (the recording order kept)."""
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    with AnyReader([src], default_typestore=ts) as r, \
            Writer(dst, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        out = {c.topic: w.add_connection(c.topic, c.msgtype, typestore=ts)
               for c in r.connections}
        for c, t, raw in r.messages():
            if c.topic == "/odom":
                msg = r.deserialize(raw, c.msgtype)
                s = msg.header.stamp
                ns = round((s.sec + s.nanosec * 1e-9 + shift(s.sec + s.nanosec * 1e-9))
                           * 1e9)
                s.sec, s.nanosec = ns // 10**9, ns % 10**9
                raw = ts.serialize_cdr(msg, c.msgtype)
            w.write(out[c.topic], t, raw)
    return dst


def test_odometry_stamps_that_run_backwards_are_refused(sim, tmp_path):
    """Was: sorted by stamp, the reversed stretch woven back in, x 1.99 m off, exit 0."""
    from navfail.data import bags, logs

    bag = _bag(sim, tmp_path / "bag")
    settings = bags.BagImport.from_dict({"topics": {"odom": "/odom", "scan": "/scan"}})
    clean = bags.import_bags(bag, settings)
    t0 = float(clean.columns["t"][0])
    # 5 s of odometry stamped 5 s early, 20 s into the first episode
    jumped = _rewrite_bag(bag, tmp_path / "jumped",
                          lambda t: -5.0 if t0 + 20.0 <= t < t0 + 25.0 else 0.0)
    with pytest.raises(logs.LogError, match=r"topic '/odom' \(topics.odom\): header stamps "
                       r"run backwards by 4\.9\d\d s at message"):
        bags.import_bags(jumped, settings)
    # time running backwards over 5 s in steps of 0.05 s: each step is within the
    # tolerance, the stream is not
    slow = _rewrite_bag(bag, tmp_path / "slow",
                        lambda t: -2.0 * (t - t0 - 20.0) if t0 + 20.0 <= t < t0 + 25.0 else 0.0)
    with pytest.raises(logs.LogError, match=r"topic '/odom' \(topics.odom\): header stamps "
                       r"run backwards by [1-9]\.\d\d\d s at message"):
        bags.import_bags(slow, settings)
    # stamps reordered by less than the tolerance are publishers' jitter: sorted, kept
    # (every other 20 Hz message 70 ms late: each falls 20 ms behind the one before it)
    jitter = _rewrite_bag(bag, tmp_path / "jitter", lambda t: 0.07 * (round(t * 20) % 2))
    assert abs(bags.import_bags(jitter, settings).n_ticks - clean.n_ticks) <= 1
    with pytest.raises(ConfigError, match="max_stamp_backstep_s: must be a finite number "
                       ">= 0"):
        bags.BagImport.from_dict({"topics": {"odom": "/odom", "scan": "/scan"},
                                  "max_stamp_backstep_s": -1})


def test_a_replay_that_scores_nothing_is_an_error(trained, tmp_path, capsys, monkeypatch):
    """Was: ``240 ticks, 0 scored`` and exit 0, alerts.csv without one probability."""
    from dataclasses import replace

    import numpy as np

    from navfail.data import logs

    lg = logs.read_log(trained["log"]).subset(list(range(20)))
    rows = np.concatenate([np.arange(lg.offsets[k], lg.offsets[k] + 6) for k in range(20)])
    short = replace(lg, offsets=np.arange(0, 121, 6), readings=lg.readings[rows],
                    columns={c: a[rows] for c, a in lg.columns.items()})
    path = logs.write_log(tmp_path / "short.parquet", short)
    run = tmp_path / "run"
    code, out, err = script_in_process("replay", [f"monitor={trained['monitor']}",
                                                  f"log={path}", f"hydra.run.dir={run}"],
                                       capsys, monkeypatch)
    assert code == 2, err
    assert err.strip().splitlines()[-1] == (
        "error: log: no episode fills the monitor's window of 10 ticks (the longest of 20 "
        "has 6); nothing was scored. Replay longer episodes, or a monitor trained with a "
        "shorter data.windows.window")
    assert not (run / "alerts.csv").exists() and not (run / "replay.json").exists()
    # a log where some episodes are too short says how many were not scored
    mixed = logs.read_log(trained["log"]).subset([0, 1])
    both = logs.write_log(tmp_path / "mixed" / "a.parquet", mixed)
    logs.write_log(tmp_path / "mixed" / "b.parquet", replace(
        short.subset([0]), ids=["short"]))
    code, out, err = script_in_process("replay", [f"monitor={trained['monitor']}",
                                                  f"log={both.parent}",
                                                  f"hydra.run.dir={tmp_path / 'r2'}"],
                                       capsys, monkeypatch)
    assert code == 0, err
    assert "1 episode(s) shorter than the monitor's window of 10 ticks" in out


@pytest.mark.parametrize(("args", "message"), [
    (["policies=[]"], "policies: must list at least 1 entry, got []"),
    (["weightings=[]"], "weightings: must list at least 1 entry, got []"),
    (["debounce=[]"], "debounce: must list at least 1 entry, got []"),
    (["target_fprs=[]", "thresholds=[]"], "target_fprs, thresholds: both empty"),
    (["policies=[graded]", "debounce=[[3,5]]"], "debounce: the graded response runs only "
     "with [1, 1]"),
])
def test_a_closed_loop_with_nothing_to_monitor_is_refused(args, message, tmp_path, capsys,
                                                           monkeypatch):
    """Was: ``policies=[]`` trained a monitor, drove none, and wrote a verdict, exit 0."""
    code, _, err = script_in_process("closed_loop", [*args, f"hydra.run.dir={tmp_path}"],
                                     capsys, monkeypatch,
                                     {"NAVFAIL_CACHE_DIR": str(tmp_path / "cache")})
    assert code == 2, err[-2000:]
    assert err.strip().splitlines()[-1].startswith(f"error: {message}")


def test_a_log_with_100000_beam_angles_gets_a_short_message_naming_the_metadata(
        trained, tmp_path, capsys, monkeypatch):
    """Was: one line of 989,002 characters listing r5 ... r99999."""
    import json

    import pyarrow.parquet as pq

    from navfail.data import logs

    table = pq.read_table(trained["log"])
    meta = json.loads(table.schema.metadata[logs.META_KEY])
    meta["beam_angles_deg"] = [0.0] * 100_000
    path = tmp_path / "wide.parquet"
    pq.write_table(table.replace_schema_metadata({logs.META_KEY: json.dumps(meta)}), path)
    with pytest.raises(logs.LogError) as e:
        logs.read_log(path)
    msg = str(e.value)
    assert len(msg) < 600 and "metadata beam_angles_deg lists 100,000 beams" in msg
    assert "99,995 of their range columns are missing" in msg and "r99999" in msg
    code, _, err = script_in_process("train", ["data=logs", f"data.path={path}", "model=lr",
                                               f"hydra.run.dir={tmp_path / 'run'}"],
                                     capsys, monkeypatch)
    line = err.strip().splitlines()[-1]
    assert code == 2 and len(line) < 700 and "beam_angles_deg" in line


def test_every_script_message_is_bounded(capsys):
    from navfail.checks import MAX_MESSAGE, ConfigError
    from navfail.cli import run_validated

    def huge():
        raise ConfigError("data.path: " + "x" * 1_000_000)

    with pytest.raises(SystemExit) as e:
        run_validated(huge)
    err = capsys.readouterr().err
    assert e.value.code == 2 and len(err.strip()) <= MAX_MESSAGE + len("error: ")
    assert err.startswith("error: data.path: xxx") and "characters cut" in err


@pytest.mark.parametrize("fmt", ["torchscript", "export"])
def test_weights_that_do_not_fit_their_architecture_name_both(trained, tmp_path, fmt):
    """Was: ``Unexpected key(s) in state_dict`` traceback, through both export paths."""
    import torch

    from navfail.checks import ConfigError
    from navfail.training.export import export_monitor

    ck = torch.load(trained["ckpt"], weights_only=True)
    ck["hyper_parameters"]["arch"] = "mlp"  # an LR's weights, labelled as an MLP
    bad = tmp_path / "bad.ckpt"
    torch.save(ck, bad)
    out = tmp_path / ("m.pt" if fmt == "torchscript" else "m.pt2")
    with pytest.raises(ConfigError) as e:
        export_monitor(bad, out, fmt=fmt)
    msg = str(e.value)
    assert msg.startswith(f"ckpt: {bad}: its weights do not fit the architecture it names "
                          "(arch 'mlp'")
    assert "'layers.0.weight': [128, 21]" in msg and "'linear.weight': [1, 21]" in msg
    assert not out.exists()


@pytest.mark.parametrize(("args", "message"), [
    (["hydra/launcher=joblib", "hydra.launcher.n_jobs=0"],
     "hydra.launcher.n_jobs: must be a non-zero integer"),
    (["hydra/launcher=joblib", "hydra.launcher.backend=dask"],
     "hydra.launcher.backend: unknown 'dask'"),
    (["hydra/launcher=submitit_local", "hydra.launcher.timeout_min=0"],
     "hydra.launcher.timeout_min: must be an integer >= 1, got 0"),
    (["hydra/launcher=submitit_slurm", "hydra.launcher.cpus_per_task=0"],
     "hydra.launcher.cpus_per_task: must be an integer >= 1, got 0"),
])
def test_launcher_settings_are_checked_before_the_sweep(args, message, tmp_path, capsys,
                                                        monkeypatch):
    """Was: joblib's ``ValueError: n_jobs == 0 in Parallel has no meaning`` traceback."""
    code, _, err = script_in_process("train", ["-m", *args, "model=lr",
                                               f"hydra.sweep.dir={tmp_path}"], capsys,
                                     monkeypatch)
    assert code == 2, err[-2000:]
    assert err.strip().splitlines()[-1].startswith(f"error: {message}")
    assert not list(tmp_path.glob("*/metrics.json"))


def test_ray_launcher_settings_are_checked():
    from navfail.checks import ConfigError
    from navfail.cli import check_launcher

    ray = "hydra_plugins.navfail_ray_launcher.ray_launcher.RayLauncher"  # navfail's plugin
    with pytest.raises(ConfigError, match=r"hydra.launcher.ray.remote.num_cpus: must be a "
                       r"finite number > 0, got 0"):
        check_launcher({"_target_": ray, "ray": {"remote": {"num_cpus": 0}}})
    check_launcher({"_target_": ray, "ray": {"init": {"num_cpus": 2},
                                            "remote": {"num_cpus": 1}}})


@pytest.mark.parametrize("args", [["data.windows.window=600"],
                                  ["data.windows.horizon=100000"]])
def test_simulate_refuses_windows_no_episode_can_fill(args, tmp_path, capsys, monkeypatch):
    """Was: exit 0 and ``near-miss windows inside the event nan%``."""
    code, out, err = script_in_process("simulate", [*args, f"hydra.run.dir={tmp_path}"],
                                       capsys, monkeypatch,
                                       {"NAVFAIL_CACHE_DIR": str(tmp_path / "cache")})
    assert code == 2, out + err
    assert err.strip().splitlines()[-1].startswith("error: data.windows: window + horizon")
    assert "nan" not in out


@pytest.mark.parametrize(("arg", "message"), [
    ("model.optimizer.lr=-0.01", "model.optimizer.lr: -0.01 refused: Invalid learning rate"),
    ("model.optimizer.weight_decay=-1", "model.optimizer.weight_decay: -1 refused"),
    ("trainer.accelerator=quantum", "trainer.accelerator: 'quantum' refused: You selected an "
     "invalid accelerator name"),
    ("trainer.devices=0", "trainer.devices: 0 refused"),
    ("+trainer.max_epoch=3", "trainer.max_epoch: 3 refused: Trainer.__init__() got an "
     "unexpected keyword argument 'max_epoch'"),
    ("model.net.hidden=[64,0]", "model.net.hidden: must be an integer >= 1, got 0"),
    ("model.net.dropout=1.5", "model.net.dropout: must be a finite number in [0, 1)"),
])
def test_settings_handed_to_torch_and_lightning_are_named(arg, message, tmp_path, capsys,
                                                         monkeypatch):
    """Was: raw tracebacks from torch (``Invalid learning rate``) and Lightning, after the
    data were built."""
    from navfail.training import train as train_job

    def built(*a, **k):
        raise AssertionError("data built before the settings were checked")

    # the job's own name for it: patching navfail.data.load.load_table instead would bind
    # the fake into the job module if this test happened to import it first
    monkeypatch.setattr(train_job, "load_table", built)
    code, _, err = script_in_process("train", ["model=mlp", arg, f"hydra.run.dir={tmp_path}"],
                                     capsys, monkeypatch)
    assert code == 2, err[-2000:]
    assert err.strip().splitlines()[-1].startswith(f"error: {message}")


@pytest.mark.parametrize(("arg", "message"), [
    ("threshold=high", "threshold: must be a finite number in [0, 1], got 'high'"),
    ("threshold=1.5", "threshold: must be a finite number in [0, 1], got 1.5"),
    ("format=tflite", "format: unknown 'tflite'; allowed: torchscript, onnx, export"),
])
def test_export_settings(trained, arg, message, tmp_path, capsys, monkeypatch):
    """Was: ``threshold=high`` ended in ``ValueError: could not convert string to float``."""
    code, _, err = script_in_process("export", [f"ckpt={trained['ckpt']}", arg,
                                                f"out={tmp_path / 'm.monitor.pt'}",
                                                f"hydra.run.dir={tmp_path / 'run'}"],
                                     capsys, monkeypatch)
    assert code == 2, err[-2000:]
    assert err.strip().splitlines()[-1] == f"error: {message}"


# ------------------------------------------------------------------ faults mid-work

#: Runs a script with one library call replaced by a stand-in that signals (a marker file)
#: and then waits to be killed: the moment a kill -9 lands is chosen, not guessed.
_PAUSED = """
import pathlib, runpy, sys, time
marker, moment, script, *args = sys.argv[1:]

def pause(*a, **k):
    pathlib.Path(marker).write_text(moment)
    time.sleep(600)

if moment == "reading":
    import navfail.data.bags as bags
    real = bags._episodes
    def reading(*a, **k):
        pause()
    bags._episodes = reading
else:
    import pyarrow.parquet as pq
    real = pq.write_table
    def writing(table, where, **k):
        real(table, where, **k)  # the whole file under the temporary name, then half of it
        data = pathlib.Path(where).read_bytes()
        pathlib.Path(where).write_bytes(data[: len(data) // 2])
        pause()
    pq.write_table = writing
sys.argv = [script, *args]
runpy.run_path(script, run_name="__main__")
"""


@pytest.mark.slow  # in .ci/run (make test-all), not make test
@pytest.mark.parametrize("moment", ["reading", "writing"])
def test_kill_9_during_an_import_leaves_nothing_under_the_target(sim, moment, tmp_path,
                                                                 capsys, monkeypatch):
    import signal
    import subprocess
    import sys
    import time

    from navfail.data import logs
    from tests.conftest import child_env

    bag = _bag(sim, tmp_path / "bag")
    out = tmp_path / "out" / "robot.parquet"
    marker = tmp_path / "marker"
    args = [f"bags={bag}", f"out={out}", f"hydra.run.dir={tmp_path / 'run'}"]
    p = subprocess.Popen([sys.executable, "-c", _PAUSED, str(marker), moment,
                          str(ROOT / "scripts" / "import_bag.py"), *args],
                         env=child_env(NAVFAIL_ROOT=str(ROOT)), cwd=ROOT,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    t0 = time.monotonic()
    while not marker.exists():
        assert p.poll() is None, p.communicate()[1].decode()[-2000:]
        assert time.monotonic() - t0 < 120
        time.sleep(0.02)
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=60)
    assert p.returncode == -signal.SIGKILL
    assert not out.exists()  # nothing, or a temporary file, never half a log
    leftovers = [f.name for f in out.parent.glob("*")] if out.parent.exists() else []
    assert all(f.startswith("robot.parquet.") and f.endswith(".tmp") for f in leftovers)
    assert bool(leftovers) == (moment == "writing")
    code, _, err = script_in_process("import_bag", args, capsys, monkeypatch)
    assert code == 0, err[-2000:]
    assert logs.read_log(out).n_episodes == sim[1].n_episodes


def _tmpfs(path, kib: int):
    """A ``kib``-KiB tmpfs at ``path`` (a full disk that is real), or a skip where this user
    may not mount one (the suite runs as root in CI, where it always runs)."""
    import subprocess

    path.mkdir(parents=True, exist_ok=True)
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={kib}k", "tmpfs", str(path)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({r.stderr.strip()[:80]}); run as root")
    return path


def _umount(path):
    import subprocess

    subprocess.run(["umount", str(path)], check=True)


def test_a_full_disk_during_replay_and_export_is_one_line_and_no_truncated_file(
        trained, tmp_path, capsys, monkeypatch):
    from navfail.data import logs

    log = logs.write_log(tmp_path / "two.parquet",
                         logs.read_log(trained["log"]).subset([0, 1]))
    # the sizes on a roomy disk first
    code, _, err = script_in_process("replay", [f"monitor={trained['monitor']}", f"log={log}",
                                                f"hydra.run.dir={tmp_path / 'roomy'}"],
                                     capsys, monkeypatch)
    assert code == 0, err
    csv_kib = (tmp_path / "roomy" / "alerts.csv").stat().st_size // 1024
    bag_kib = sum(f.stat().st_size for f in (tmp_path / "roomy" / "alerts").iterdir()) // 1024
    fig_kib = max(f.stat().st_size for f in (tmp_path / "roomy" / "figures").iterdir()) // 1024
    # the bag is written beside the table, so a disk that fits neither fails on one of
    # them; a disk that fits both fails on a figure
    cases = {"alerts": min(csv_kib, bag_kib) // 2,
             "figures": csv_kib + bag_kib + 24 + fig_kib // 2}
    for what, kib in cases.items():
        disk = _tmpfs(tmp_path / f"disk_{what}", kib)
        try:
            code, _, err = script_in_process("replay", [
                f"monitor={trained['monitor']}", f"log={log}", f"hydra.run.dir={disk}",
                "hydra.job_logging.root.handlers=[console]"], capsys, monkeypatch)
            line = err.strip().splitlines()[-1]
            assert code == 1, err[-2000:]
            assert line.startswith(f"error: {disk}/") and "No space left on device" in line
            assert f"/{what}" in line, line
            files = [p for p in disk.rglob("*") if p.is_file()]
            assert not [p for p in files if p.suffix == ".tmp" or ".tmp-" in str(p)]
            if what == "alerts":  # neither the table nor the bag under its name
                assert not (disk / "alerts.csv").exists()
                assert not (disk / "alerts").exists()
            else:  # the table is whole; the figure that did not fit is absent, not cut
                assert (disk / "alerts.csv").read_bytes() == \
                    (tmp_path / "roomy" / "alerts.csv").read_bytes()
                for png in (disk / "figures").glob("*.png"):
                    assert png.read_bytes() == (tmp_path / "roomy" / "figures" /
                                                png.name).read_bytes()
        finally:
            _umount(disk)
    disk = _tmpfs(tmp_path / "disk_export", 64)
    try:
        code, _, err = script_in_process("export", [f"ckpt={trained['ckpt']}",
                                                    f"out={disk / 'm.monitor.pt'}",
                                                    f"hydra.run.dir={tmp_path / 'exp'}"],
                                         capsys, monkeypatch)
        assert code == 1, err[-2000:]
        assert err.strip().splitlines()[-1].startswith(
            f"error: {disk / 'm.monitor.pt'}: cannot write it (No space left on device); "
            "nothing was written under that name")
        assert list(disk.iterdir()) == []
    finally:
        _umount(disk)


def test_a_monitor_file_replaced_under_a_running_monitor_changes_nothing_until_reload(
        trained, tmp_path):
    import shutil

    import numpy as np

    from navfail.checks import ConfigError
    from navfail.data import logs
    from navfail.monitor.streaming import StreamingMonitor
    from navfail.replay import monitor_rows
    from navfail.training.export import export_monitor

    path = tmp_path / "live.pt"
    shutil.copy(trained["monitor"], path)
    running, reference = StreamingMonitor(path), StreamingMonitor(trained["monitor"])
    log = logs.read_log(trained["log"])
    rows = monitor_rows(running.meta, log, 0)
    other = export_monitor(trained["ckpt"], tmp_path / "other.pt", threshold=0.01)
    for i, row in enumerate(rows[:200]):
        if i == 50:
            path.write_bytes(b"not a monitor")  # overwritten in place
        if i == 100:
            shutil.copy(other, path)  # replaced by another monitor
        assert running.push(row) == reference.push(row)
    # reload validates before it swaps: a bad file leaves the running monitor as it was
    path.write_bytes(b"garbage")
    with pytest.raises(ConfigError, match="is not a TorchScript file"):
        running.reload(path)
    assert running.push(rows[200]) == reference.push(rows[200])
    # a good one takes over with the buffered window: no gap in the predictions
    running.reload(other)
    after = StreamingMonitor(other)
    for row in rows[191:201]:
        after.push(row)
    for row in rows[201:260]:
        a, b = running.push(row), after.push(row)
        assert a.ready and a == b
    assert running.threshold == 0.01 and np.isfinite(a.probability)


# ------------------------------------------------------------------ load held (slow)


def _rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    raise AssertionError("no VmRSS")


@pytest.mark.slow
def test_soak_an_hour_of_ticks_through_streaming_push(tmp_path):
    """A simulated one-hour log at 20 Hz (72,000 ticks; the simulator's episodes back to
    back) through ``StreamingMonitor.push`` of an MLP monitor: resident memory grows by
    at most 10 MB after the first 10 % of ticks, and over the last 10 % the long-running
    monitor's median latency is within 1.2x of a fresh monitor's, fed the same ticks
    interleaved with it (so both see the same machine: this machine's speed drifts by up
    to 1.5x within a run, which a first-10 % against last-10 % comparison would read as
    the monitor's). Prints every figure, the first 10 %'s p99 too (docs/monitor.md)."""
    import gc
    import time

    import numpy as np

    from navfail.monitor.streaming import StreamingMonitor
    from navfail.replay import monitor_rows
    from navfail.sim import SimConfig, simulate
    from navfail.training.export import export_monitor
    from tests.conftest import train_in_process

    cfg = SimConfig.from_dict({"n_episodes": 160})
    log = sim_recordings.log_from_episodes(simulate(cfg, 0), cfg)
    got = train_in_process([*DATA, "model=mlp", "model.max_epochs=3", "fold=0",
                            "tensorboard=false", f"paths.cache_dir={tmp_path / 'cache'}"],
                           tmp_path / "run")
    path = export_monitor(got["folds"][0]["checkpoint"], tmp_path / "m.pt")
    stream, fresh = StreamingMonitor(path), StreamingMonitor(path)
    n, tenth = 72_000, 7_200
    ticks = []  # (episode start?, row), one hour of them
    for k in range(log.n_episodes):
        rows = monitor_rows(stream.meta, log, k).tolist()
        ticks += [(j == 0, r) for j, r in enumerate(rows)]
        if len(ticks) >= n:
            break
    assert len(ticks) >= n
    ticks = ticks[:n]
    lat = np.empty(n)
    lat_fresh = np.empty(tenth)
    gc.collect()
    for i, (start, row) in enumerate(ticks):
        if start:
            stream.reset()
        if i < n - tenth:
            t = time.perf_counter_ns()
            stream.push(row)
            lat[i] = time.perf_counter_ns() - t
            if i == tenth - 1:
                rss_first = _rss_mb()
            continue
        if start or i == n - tenth:
            fresh.reset()
        pair = [(stream, lat, i), (fresh, lat_fresh, i - (n - tenth))]
        for mon, out, j in (pair if i % 2 else pair[::-1]):  # alternate who goes first
            t = time.perf_counter_ns()
            mon.push(row)
            out[j] = time.perf_counter_ns() - t
    rss_end = _rss_mb()
    p99 = {"first 10 %": np.percentile(lat[:tenth], 99),
           "last 10 %": np.percentile(lat[-tenth:], 99),
           "fresh, last 10 %": np.percentile(lat_fresh, 99)}
    growth = rss_end - rss_first
    print(f"\nsoak: {n} ticks; RSS {rss_first:.1f} MB after the first 10 %, {rss_end:.1f} MB "
          f"at the end (+{growth:.2f} MB); p50 {np.median(lat) / 1e3:.1f} us; p99 "
          + ", ".join(f"{k} {v / 1e3:.1f} us" for k, v in p99.items())
          + f"; last 10 % / fresh {p99['last 10 %'] / p99['fresh, last 10 %']:.3f}, "
          f"last 10 % / first 10 % {p99['last 10 %'] / p99['first 10 %']:.3f}")
    assert growth <= 10.0
    # judged on the median: a monitor that slows with age slows every tick, while the
    # p99 of 7,200 ticks is 72 ticks that one scheduler hiccup moves (1.59x in one fresh
    # clone's run, under 1.2x in the others); the p99s are printed beside it
    assert np.median(lat[-tenth:]) <= 1.2 * np.median(lat_fresh)


def _peak_replay_rss_mb(monitor, folder, run) -> tuple[float, str]:
    """Peak resident memory (MB) of ``scripts/replay.py`` over ``folder``, in a fresh
    interpreter."""
    import subprocess
    import sys

    from tests.conftest import child_env

    code = ("import resource, runpy, sys; sys.argv = sys.argv[1:]\n"
            "try:\n    runpy.run_path(sys.argv[0], run_name='__main__')\n"
            "finally:\n    print('peak_kb', resource.getrusage(resource.RUSAGE_SELF)"
            ".ru_maxrss, file=sys.stderr)")
    r = subprocess.run([sys.executable, "-c", code, str(ROOT / "scripts" / "replay.py"),
                        f"monitor={monitor}", f"log={folder}", "bag=simulated",
                        "max_figures=0", f"hydra.run.dir={run}"],
                       capture_output=True, text=True, env=child_env(NAVFAIL_ROOT=str(ROOT)),
                       cwd=ROOT, timeout=1800)
    assert r.returncode == 0, r.stderr[-2000:]
    peak = [ln for ln in r.stderr.splitlines() if ln.startswith("peak_kb")][-1]
    return int(peak.split()[1]) / 1024, r.stdout


@pytest.mark.slow
def test_replay_of_200_bags_runs_in_the_memory_of_one(trained, tmp_path):
    """``replay.py`` over a folder of 200 bags holds one bag at a time: its peak resident
    memory over 200 bags is within 10 MB of its peak over 20. Prints both."""
    import shutil

    import numpy as np

    from navfail.sim import SimConfig, simulate

    cfg = SimConfig.from_dict({"n_episodes": 10})
    src = tmp_path / "src"
    for k in range(10):
        sim_recordings.write_bag(simulate(cfg, 0, np.array([k])), cfg, src / f"s{k}", "mcap")
    peaks = {}
    for n in (20, 200):
        folder = tmp_path / f"bags{n}"
        for j in range(n):
            shutil.copytree(src / f"s{j % 10}", folder / f"b{j:03d}")
        peaks[n], out = _peak_replay_rss_mb(trained["monitor"], folder, tmp_path / f"r{n}")
        assert f"{n} episode(s)" in out
    print(f"\nreplay peak RSS: 20 bags {peaks[20]:.1f} MB, 200 bags {peaks[200]:.1f} MB "
          f"(+{peaks[200] - peaks[20]:.1f} MB)")
    assert peaks[200] - peaks[20] <= 10.0


# ------------------------------------------------------------------ found by a hostile review


@pytest.mark.parametrize(("job", "args", "message"), [
    ("import_bag", ["bags=x", "out=x.parquet", "overwrite=no"],
     "overwrite: must be true or false, got 'no'"),
    ("simulate", ["force=maybe"], "force: must be true or false, got 'maybe'"),
    ("simulate", ["overwrite=off"], "overwrite: must be true or false, got 'off'"),
    ("reproduce", ["profile=quick", "publish=maybe"], "publish: must be true or false"),
    ("reproduce", ["profile=quick", "publish=true"], "publish: the quick profile is a smoke"),
    ("reproduce", ["profile=quick", "force=maybe"], "force: must be true or false"),
    ("reproduce", ["profile=quick", "seed=abc"], "seed: must be an integer >= 0, got 'abc'"),
    ("reproduce", ["profile=quick", "analysis=123"], "analysis: must be a list"),
    ("reproduce", ["profile=quick", "+analyses.foo=1"], "analyses.foo: unknown setting"),
    ("export", ["ckpt=[a,b]"], "ckpt: must be a file or folder path, got ['a', 'b']"),
    ("export", ["ckpt=x.ckpt", "out=123"], "out: must be a file or folder path, got 123"),
    ("replay", ["monitor=123", "log=x"], "monitor: must be a file or folder path, got 123"),
    ("replay", ["monitor=x", "log=[a,b]"], "log: must be a file or folder path"),
    ("replay", ["monitor=x.pt", "log=/no/such.parquet"], "monitor: no such file x.pt"),
    ("import_bag", ["bags=123", "out=x.parquet"], "bags: must be a file or folder path"),
    ("import_bag", ["bags=x", "out=123"], "out: must be a file or folder path, got 123"),
    ("import_bag", ["bags=x", "out=x.parquet", "bag.dt=1e-9"],
     "bag.dt: must be a finite number >= 0.001, got 1e-09"),
    ("import_bag", ["bags=x", "out=x.parquet", "bag.max_range=-5"], "bag.max_range: must be"),
    ("import_bag", ["bags=x", "out=x.parquet", "bag.beam_angles_deg=[0,0]"],
     "bag.beam_angles_deg: each beam direction once (angles modulo 360), got [0.0, 0.0]"),
    ("import_bag", ["bags=x", "out=x.parquet", "bag.beam_angles_deg=[-180,180]"],
     "bag.beam_angles_deg: each beam direction once"),
    ("simulate", ["export=same.parquet", "export_bag=same.parquet"],
     "export_bag: same.parquet must differ from export (same.parquet)"),
    ("simulate", ["export=123"], "export: must be a file or folder path, got 123"),
    ("train", ["data=logs", "data.path=123"], "data.path: must be a file or folder path"),
    ("train", ["model=lr", "data.windows.n_normal=0"],
     "data.windows.n_normal: must be an integer >= 1, got 0"),
    ("train", ["model=lr", "+model.foo=1"], "model.foo: unknown setting of"),
    ("train", ["model=xgb", "+model.foo=1"], "model.foo: unknown XGBoost setting"),
    ("train", ["+foo=1"], "foo: unknown setting; allowed: calibration, ckpt_path"),
    ("train", ["tensorboard=maybe"], "tensorboard: must be true or false, got 'maybe'"),
    ("train", ["save_checkpoints=2"], "save_checkpoints: must be true or false, got 2"),
    ("export", ["+foo=1"], "foo: unknown setting; allowed: allow_silent, ckpt, format, out"),
    ("closed_loop", ["+weighting_params.fixed.lam=-5"],
     "weighting_params.fixed.lam: must be a finite number >= 0, got -5"),
])
def test_settings_a_hostile_review_found(job, args, message, tmp_path, capsys, monkeypatch):
    """Each was a raw traceback, a wrong name, or silently accepted (``overwrite=no``
    replaced the file: any non-empty string was true; ``publish=maybe`` overwrote the
    committed report with the quick profile's)."""
    code, _, err = script_in_process(job, [*args, f"hydra.run.dir={tmp_path}"], capsys,
                                     monkeypatch, {"NAVFAIL_CACHE_DIR": str(tmp_path / "c")})
    assert code == 2, err[-2000:]
    assert err.strip().splitlines()[-1].startswith(f"error: {message}"), err[-500:]


def test_replay_names_the_log_setting(trained, tmp_path, capsys, monkeypatch):
    (tmp_path / "empty").mkdir()
    for log, message in ((tmp_path / "none.parquet", "log: no such file or folder"),
                         (tmp_path / "empty", "log: ")):
        code, _, err = script_in_process("replay", [f"monitor={trained['monitor']}",
                                                    f"log={log}",
                                                    f"hydra.run.dir={tmp_path / 'r'}"],
                                         capsys, monkeypatch)
        assert code == 2 and err.strip().splitlines()[-1].startswith(f"error: {message}")


def _edit_log(trained, tmp_path, edit_meta=None, edit_table=None):
    import json

    import pyarrow as pa
    import pyarrow.parquet as pq

    from navfail.data import logs

    table = pq.read_table(trained["log"])
    meta = json.loads(table.schema.metadata[logs.META_KEY])
    if edit_meta:
        meta = edit_meta(meta)
    if edit_table:
        table = edit_table(table, pa)
    path = tmp_path / "edited.parquet"
    pq.write_table(table.replace_schema_metadata({logs.META_KEY: json.dumps(meta)}), path)
    return path


def _huge_x(table, pa):
    x = table.column("x").to_numpy().copy()
    x[30] = 1e30
    return table.set_column(table.column_names.index("x"), "x", pa.array(x))


@pytest.mark.parametrize(("edit_meta", "edit_table", "message"), [
    (None, _huge_x, r"episode 0, column 'x': 1e\+30 at tick 30 \(t = 3\.000 s\); a pose or "
     r"velocity must be within \+-1e\+06"),
    (lambda m: {**m, "v_max": -1}, None, r"metadata v_max: must be a finite number > 0"),
    (lambda m: {**m, "v_max": "abc"}, None, r"metadata v_max: must be a finite number > 0"),
    (lambda m: [1, 2], None, r"the 'navfail' metadata must be a JSON object, got list"),
    (lambda m: {**m, "goal": [1]}, None, r"the file, metadata goal: must be \[x, y\]"),
    (lambda m: {**m, "start": "abc"}, None, r"the file, metadata start: must be \[x, y\]"),
    (lambda m: {**m, "episodes": []}, None, r"metadata episodes must map each episode id"),
    (lambda m: {**m, "episodes": {**m["episodes"], "0": {**m["episodes"]["0"],
                                                         "goal": [1e9, 0]}}}, None,
     r"episode 0, metadata goal: must be \[x, y\], finite and within \+-1e\+06 m"),
])
def test_log_values_and_metadata_a_hostile_review_found(trained, tmp_path, edit_meta,
                                                        edit_table, message):
    """Each was accepted (a negative v_max trained; a file-level goal of [1] was never
    read) or failed late (a finite huge x reached training as NaN features, sklearn's
    ``Input contains NaN`` traceback; replay named no file, episode or tick)."""
    from navfail.data import logs

    path = _edit_log(trained, tmp_path, edit_meta, edit_table)
    with pytest.raises(logs.LogError, match=message):
        logs.read_log(path)


def test_a_bag_topic_named_but_absent_is_refused(sim, tmp_path):
    """Was: skipped silently, and the labels changed (near-miss ticks 191 -> 89)."""
    from navfail.data import bags, logs

    bag = _bag(sim, tmp_path / "bag")
    s = bags.BagImport.from_dict({"topics": {"odom": "/odom", "scan": "/scan",
                                             "clearance": "/nope"}})
    with pytest.raises(logs.LogError, match=r"no topic '/nope' \(topics.clearance\); the bag "
                       r"has \['/bumper', '/clearance', "):
        bags.import_bags(bag, s)


def test_checkpoints_and_monitors_a_hostile_review_found(trained, tmp_path):
    import shutil

    import torch

    from navfail.checks import ConfigError
    from navfail.models.checkpoints import read_checkpoint
    from navfail.monitor.module import load_script
    from navfail.monitor.streaming import StreamingMonitor
    from navfail.training.export import export_monitor

    ck = torch.load(trained["ckpt"], weights_only=True)
    ck["state_dict"] = {k: torch.full_like(v, float("nan")) if v.is_floating_point() else v
                        for k, v in ck["state_dict"].items()}
    torch.save(ck, tmp_path / "nan.ckpt")
    with pytest.raises(ConfigError, match=r"weights \['linear.weight', 'linear.bias'\] are "
                       "not finite"):
        export_monitor(tmp_path / "nan.ckpt", tmp_path / "nan.pt")
    # a monitor file with NaN weights (written by hand) is refused on load and on reload
    m = load_script(trained["monitor"])
    with torch.no_grad():
        m.net.linear.weight.fill_(float("nan"))
    m.save(str(tmp_path / "nan_monitor.pt"))
    with pytest.raises(ConfigError, match="are not finite"):
        load_script(tmp_path / "nan_monitor.pt")
    running = StreamingMonitor(trained["monitor"])
    with pytest.raises(ConfigError, match="are not finite"):
        running.reload(tmp_path / "nan_monitor.pt")
    for bad in (torch.nn.Linear(2, 1), None, 3):
        with pytest.raises(ConfigError, match="is not a navfail monitor"):
            running.reload(bad)
    # a folder, an unpickled object and a truncated file, each said plainly
    shutil.copy(trained["ckpt"], tmp_path / "trunc.ckpt")
    data = (tmp_path / "trunc.ckpt").read_bytes()
    (tmp_path / "trunc.ckpt").write_bytes(data[: len(data) // 3])
    torch.save({"x": torch.nn.Linear(1, 1)}, tmp_path / "obj.ckpt")
    for path, message in ((tmp_path, "is a folder; give the checkpoint file"),
                          (tmp_path / "obj.ckpt", "holds more than tensors and plain data"),
                          (tmp_path / "trunc.ckpt", "is not a readable checkpoint (truncated")):
        with pytest.raises(ConfigError, match=re.escape(message)) as e:
            read_checkpoint(path)
        assert len(str(e.value)) < 500 and "\n" not in str(e.value)


def test_streaming_push_refuses_what_is_not_one_timestep_of_numbers(trained):
    """Was: raw RuntimeError, OverflowError and AttributeError, or silent acceptance of
    numeric strings, bools, None (read as no echo) and misspelt channel names."""
    import torch

    from navfail.checks import ConfigError
    from navfail.monitor.streaming import StreamingMonitor

    s = StreamingMonitor(trained["monitor"])
    good = [1.0, 1.0, 0.5, 0.4, 0.0, 2.0, 3.0, 4.0, 5.0, 5.0][: s.n_channels]
    assert s.push(torch.tensor(good, requires_grad=True)).steps_needed == 9
    for bad in ([10**400, *good[1:]], ["1"] * len(good), [True] * len(good),
                [None, *good[1:]], [good], None, "1,2,3"):
        with pytest.raises(ConfigError, match="step: expected"):
            s.push(bad)
    with pytest.raises(ConfigError, match=r"unknown \['zz'\]"):
        s.push({**dict(zip(s.channels, good, strict=True)), "zz": 1.0})
    assert s.steps_needed() == 9  # nothing bad entered the buffer


def test_a_second_run_of_the_same_name_keeps_the_first_runs_checkpoints(tmp_path):
    """Was: ``hydra.run.dir=a/run`` then ``hydra.run.dir=b/run`` wrote both runs' checkpoints
    to ``checkpoints/train/run/`` and the second replaced the first's, exit 0."""
    from tests.conftest import train_in_process

    shared = [*DATA, "model=lr", "model.max_epochs=2", "fold=0", "tensorboard=false",
              f"paths.checkpoint_dir={tmp_path / 'ckpt'}"]
    first = train_in_process(shared, tmp_path / "a" / "run")["folds"][0]["checkpoint"]
    before = open(first, "rb").read()
    second = train_in_process([*shared, "seed=3"], tmp_path / "b" / "run")
    second = second["folds"][0]["checkpoint"]
    assert second != first and "/run-2/" in second
    assert open(first, "rb").read() == before


def test_a_ray_address_nothing_answers_at_is_named_in_seconds(monkeypatch):
    """An unreachable Ray address, for the reproduction's engine and for a sweep's
    launcher: one line naming the setting and the address, without Ray's 30 s of
    retries; ``auto`` with no cluster on this machine likewise."""
    import time

    from navfail.cli import check_ray_address
    from study.launchers import LauncherSettings

    t0 = time.perf_counter()
    with pytest.raises(ConfigError, match=r"launcher.address: nothing answers at "
                                          r"ray://127.0.0.1:1 \("):
        LauncherSettings.from_dict({"name": "ray", "address": "ray://127.0.0.1:1"})
    assert time.perf_counter() - t0 < 10
    with pytest.raises(ConfigError, match="is not 'auto', host:port or ray://host:port"):
        check_ray_address("launcher.address", "ray://nowhere")
    import ray._private.services as services

    def no_cluster(address):
        raise ConnectionError("Could not find any running Ray instance.")

    monkeypatch.setattr(services, "canonicalize_bootstrap_address_or_die", no_cluster)
    with pytest.raises(ConfigError, match=r"hydra\.launcher\.ray\.init\.address: 'auto' finds no "
                                          "running Ray cluster"):
        check_ray_address("hydra.launcher.ray.init.address", "auto")


def test_a_sweep_on_an_unreachable_ray_cluster_is_one_line(tmp_path, capsys, monkeypatch):
    code, _, err = script_in_process(
        "train", ["-m", "hydra/launcher=ray", "hydra.launcher.ray.init.address=ray://127.0.0.1:1",
                  f"hydra.sweep.dir={tmp_path}/sweep", "model=lr", "weighting=none,fixed"],
        capsys, monkeypatch)
    assert code == 2, err
    assert "hydra.launcher.ray.init.address: nothing answers at ray://127.0.0.1:1" in err
    assert "Traceback" not in err and not list((tmp_path / "sweep").glob("0*"))


@pytest.mark.parametrize("job", ["train", "export", "replay", "simulate", "import_bag",
                                 "reproduce", "closed_loop"])
def test_a_run_folder_under_a_file_is_one_line_before_any_work(job, tmp_path, capsys,
                                                                monkeypatch):
    """``hydra.run.dir=<file>/out``: Hydra would make the folder before any navfail code
    runs and end in its NotADirectoryError traceback; every job refuses it in one line."""
    (tmp_path / "a_file").write_text("x")
    code, _, err = script_in_process(job, [f"hydra.run.dir={tmp_path / 'a_file' / 'out'}"],
                                     capsys, monkeypatch)
    assert code == 2, err[-2000:]
    assert "hydra.run.dir: cannot make the folder" in err and "is a file" in err
    assert "Traceback" not in err


@pytest.mark.parametrize("job, arg, message", [
    ("train", "n_episodes=300", "n_episodes: unknown setting of train; did you mean "
                                "data.n_episodes?"),
    ("train", "modle=lr", "modle: unknown setting of train; did you mean model?"),
    ("reproduce", "n_episodes=3", "did you mean data.sim.n_episodes"),
])
def test_a_setting_the_job_lacks_names_the_one_meant(job, arg, message, capsys,
                                                     monkeypatch):
    """One spelling for one idea: a size given at the wrong level (``n_episodes=`` for
    ``data.n_episodes=``) or a typo is one line naming the settings it may have meant."""
    code, _, err = script_in_process(job, [arg], capsys, monkeypatch)
    assert code == 2 and message in err, err[-1000:]
    assert "Traceback" not in err


@pytest.mark.parametrize("job, shown, hidden", [
    ("train", ["data", "model", "weighting", "calibration", "trainer"], ["bag", "labels"]),
    ("replay", ["bag", "labels"], ["model", "weighting"]),
    ("import_bag", ["bag", "labels"], ["model", "trainer"]),
])
def test_help_lists_only_the_groups_the_job_reads(job, shown, hidden, capsys, monkeypatch):
    """``--help`` offers each job its own config groups: ``train.py --help`` must not
    offer ``bag=``, which train refuses."""
    code, out, _ = script_in_process(job, ["--help"], capsys, monkeypatch)
    groups = out.split("== Configuration groups ==")[1].split("== Config ==")[0]
    listed = {line.split(":")[0] for line in groups.splitlines() if ": " in line}
    assert code == 0 and set(shown) <= listed and not set(hidden) & listed, groups
