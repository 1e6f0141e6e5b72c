"""End to end: scripts/train.py on a few dozen episodes, every model, real configs."""

import csv
import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
import torch

from tests.conftest import ROOT, script_in_process, train_in_process

TINY = ["data.n_episodes=40", "data.windows.n_normal=800"]
FAST = {"lr": ["model.max_epochs=3"], "mlp": ["model.max_epochs=3"],
        "conv1d": ["model.max_epochs=2"], "rf": ["model.n_estimators=10"],
        "xgb": ["model.n_estimators=10"]}


def run_train(args, tmp_path, env, python, name="run"):
    cmd = [python, str(ROOT / "scripts" / "train.py"), *TINY, *args,
           f"hydra.run.dir={tmp_path}/{name}", f"paths.checkpoint_dir={tmp_path}/ckpt"]
    return subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT, timeout=600)


@pytest.mark.parametrize("model", list(FAST))
def test_every_model_trains_and_reports(model, tmp_path, capsys):
    # on unseen maps: 8 shared maps, folds grouped by map (episode folds: the tests below)
    got = train_in_process([*TINY, f"model={model}", "weighting=fixed", "fold=1",
                            "data.n_layouts=8", "data.protocol=layout_kfold", *FAST[model],
                            f"paths.cache_dir={tmp_path}/cache",
                            f"paths.checkpoint_dir={tmp_path}/ckpt"], tmp_path / "run")
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["aggregate"]["hsr"]["mean"] == got["aggregate"]["hsr"]["mean"]
    assert [f["fold"] for f in m["folds"]] == [1]
    assert m["protocol"] == "layout_kfold"
    assert m["table_info"]["layouts"] == {"mode": "shared", "distinct": 8, "layout_seed": 0}
    for k in ("accuracy", "precision", "recall", "f1", "auroc", "hsr", "cdr", "cw_f1", "fpr",
              "missed_cost"):
        assert k in m["aggregate"], k
    assert np.isfinite(m["aggregate"]["hsr"]["mean"])  # the test maps hold high-severity windows
    out = capsys.readouterr().out
    # one vocabulary: fold 1 is fold 1 on the console, in fold_1/ and in "fold": 1; one
    # fold shows its values, no spread of zero
    assert "hsr" in out and "fold 1 (of 0-4)" in out and "fold 1 of folds 0-4" in out
    assert "+/-" not in out


def _train_here(args, tmp_path, env, capsys, monkeypatch, name):
    """``run_train`` in this process."""
    code, out, err = script_in_process(
        "train", [*TINY, *args, f"hydra.run.dir={tmp_path}/{name}",
                  f"paths.checkpoint_dir={tmp_path}/ckpt"], capsys, monkeypatch, env)
    return subprocess.CompletedProcess([], code, out, err)


@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_tensorboard_checkpoint_and_resume(tmp_path, script_env, python, capsys, monkeypatch):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    r = run_train(["model=mlp", "weighting=adaptive", "fold=0", "model.max_epochs=3",
                   "model.patience=0"], tmp_path, script_env, python)
    assert r.returncode == 0, r.stderr[-3000:]
    assert (tmp_path / "run" / ".hydra" / "config.yaml").exists()
    assert "\r" not in r.stdout + r.stderr  # no progress bar when the output is a log
    tb = tmp_path / "run" / "tensorboard" / "fold_0"
    ea = EventAccumulator(str(tb), size_guidance={"tensors": 0, "images": 0})
    ea.Reload()
    scalars = set(ea.Tags()["scalars"])
    for tag in ("train/loss", "val/loss", "val/hsr", "val/cdr", "val/cw_f1", "val/auroc"):
        assert tag in scalars, (tag, scalars)
    assert len(ea.Scalars("val/hsr")) == 3  # one per epoch
    assert "test/hsr_vs_fpr" in ea.Tags()["images"]
    assert any("pr_curve" in t for t in ea.Tags()["tensors"])
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    ckpt = Path(m["folds"][0]["checkpoint"])
    ck = torch.load(ckpt, map_location="cpu", weights_only=True)
    from navfail.monitor.meta import FoldScalers, MonitorMeta

    meta = MonitorMeta.from_dict(ck["navfail"])
    scalers = FoldScalers.from_dict(ck["navfail"]["scalers"])
    assert len(scalers.feature_mean) == 21 and meta.weighting["scheme"] == "adaptive"
    assert meta.metrics is not None and meta.fold == 0 and meta.arch == "mlp"
    assert ck["hyper_parameters"]["arch"] == "mlp"
    # resume the interrupted fit from the last checkpoint
    last = ckpt.parent / "last.ckpt"
    # the resumed fit writes into the interrupted fit's folder on purpose: Lightning's
    # warning about a non-empty checkpoint folder is expected here, and asserted
    with pytest.warns(UserWarning, match="exists and is not empty"):
        r2 = _train_here(["model=mlp", "weighting=adaptive", "fold=0",
                          "model.max_epochs=5", "model.patience=0", f"ckpt_path={last}"],
                         tmp_path, script_env, capsys, monkeypatch, "resume")
    assert r2.returncode == 0, r2.stderr[-3000:]
    # the resumed fit carries on in the same folder, from epoch 3 to 5
    resumed = torch.load(last, map_location="cpu", weights_only=True)
    assert 3 < resumed["epoch"] <= 5  # past the first run's 3 epochs, within max_epochs
    m2 = json.loads((tmp_path / "resume" / "metrics.json").read_text())
    assert Path(m2["folds"][0]["checkpoint"]).parent == ckpt.parent
    # a checkpoint of another model type is refused before training
    r3 = _train_here(["model=conv1d", "fold=0", f"ckpt_path={last}"], tmp_path, script_env,
                     capsys, monkeypatch, "wrong")
    assert r3.returncode == 2 and "holds a 'mlp' model" in r3.stderr
    assert not (tmp_path / "wrong" / "metrics.json").exists()
    # a resume under other settings is refused, naming them, and the run's files survive
    before = last.read_bytes()
    r4 = _train_here(["model=mlp", "weighting=fixed", "fold=0", "seed=1",
                      f"ckpt_path={last}"], tmp_path, script_env, capsys, monkeypatch, "other")
    assert r4.returncode == 2, r4.stderr[-2000:]
    assert "was trained with other settings (weighting: checkpoint {'scheme': 'adaptive'" \
        in r4.stderr
    assert "seed: checkpoint 0, now 1" in r4.stderr
    assert last.read_bytes() == before


def test_resuming_a_checkpoint_of_other_data_is_refused(tmp_path):
    from navfail.checks import ConfigError

    common = ["model=lr", "fold=0", "tensorboard=false", f"paths.cache_dir={tmp_path}/cache",
              f"paths.checkpoint_dir={tmp_path}/ckpt"]
    m = train_in_process(["data=uci", "weighting=fixed", "model.max_epochs=3", *common],
                         tmp_path / "uci")
    ckpt = m["folds"][0]["checkpoint"]
    with pytest.raises(ConfigError, match="holds a model of 20 input features, but this data "
                                          "has 21"):
        train_in_process([*TINY, *common, f"ckpt_path={ckpt}"], tmp_path / "sim")


@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_sigterm_exits_non_zero_and_says_how_to_resume(tmp_path, script_env, python):
    import signal
    import time

    cmd = [python, str(ROOT / "scripts" / "train.py"), *TINY, "model=mlp", "fold=0",
           "model.max_epochs=100000", "model.patience=0", "tensorboard=false",
           f"hydra.run.dir={tmp_path}/run", f"paths.checkpoint_dir={tmp_path}/ckpt"]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env=script_env, cwd=ROOT)
    deadline = time.time() + 300
    while not list(tmp_path.glob("ckpt/**/last.ckpt")) and time.time() < deadline:
        time.sleep(0.2)
    time.sleep(0.5)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 143, err[-3000:]
    assert "interrupted: fold 0: SIGTERM during epoch" in err
    assert "Resume with: python scripts/train.py" in err and "fold=0 ckpt_path=" in err
    saved = err.split("ckpt_path=")[-1].split()[0]
    assert Path(saved).exists() and saved.endswith("interrupted.ckpt")
    assert not (tmp_path / "run" / "metrics.json").exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["fold=7"], "fold: must be null (all folds) or an integer in [0, 5)"),
        (["weighting.params.lam=-2", "weighting=fixed"], "lam: must be a finite number"),
        (["ckpt_path=/no/such.ckpt", "fold=0"], "ckpt_path: no such file"),
        (["calibration=crc", "+calibration.beta=1"],
         "calibration.beta: unknown setting; allowed: alpha, fraction, loss"),
        (["calibration=crc", "calibration.alpha=2"],
         "calibration.alpha: must be a finite number in (0, 1), got 2"),
        (["calibration=crc", "calibration.loss=worst"], "calibration.loss: unknown 'worst'"),
    ],
)
def test_bad_input_fails_before_training(args, message, tmp_path):
    """In-process (the script's exit code and one-line message: the test below)."""
    import os
    import re

    from hydra import compose, initialize_config_dir

    from navfail.checks import ConfigError
    from navfail.jobs.train import run as train

    os.environ.setdefault("NAVFAIL_ROOT", str(ROOT))
    with initialize_config_dir(str(ROOT / "configs"), version_base="1.3"):
        cfg = compose("train", overrides=[*TINY, *args, f"paths.cache_dir={tmp_path}/cache"])
    with pytest.raises(ConfigError, match=re.escape(message)):
        train(cfg)
    assert not (tmp_path / "cache").exists()


@pytest.mark.parametrize(("args", "code", "message"), [
    (["model=transformer"], 1, "Available options in 'model'"),
    (["fold=7"], 2, "error: fold: must be null (all folds) or an integer in [0, 5)"),
])
def test_script_exit_codes_and_one_line_errors(args, code, message, tmp_path, script_env,
                                               capsys, monkeypatch):
    got, _, err = script_in_process(
        "train", [*TINY, *args, f"hydra.run.dir={tmp_path}/run",
                  f"paths.checkpoint_dir={tmp_path}/ckpt"], capsys, monkeypatch, script_env)
    assert got == code, err[-2000:]
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "cache").exists()


def test_multirun_sweeps(tmp_path, script_env, capsys, monkeypatch):
    # Hydra's basic launcher runs the jobs one after the other, here in this process
    code, out, err = script_in_process(
        "train", ["-m", *TINY, "model=lr", "weighting=class_balanced,fixed", "fold=0",
                  "tensorboard=false", f"hydra.sweep.dir={tmp_path}/sweep",
                  f"paths.checkpoint_dir={tmp_path}/ckpt"], capsys, monkeypatch, script_env)
    assert code == 0, err[-2000:]
    runs = sorted((tmp_path / "sweep").glob("*/metrics.json"))
    assert [json.loads(p.read_text())["weighting"]["scheme"] for p in runs] == [
        "class_balanced", "fixed"]
    # the sweep ends with one table over its runs, printed and in the sweep folder
    hsr = [json.loads(p.read_text())["aggregate"]["hsr"]["mean"] for p in runs]
    assert "sweep of 2 runs" in out
    table = (tmp_path / "sweep" / "sweep_summary.md").read_text()
    assert f"| 1 | lr | fixed | sim | 1 | {hsr[1]:.3f} |" in table
    with open(tmp_path / "sweep" / "sweep_summary.csv") as f:
        assert [r["weighting"] for r in csv.DictReader(f)] == ["class_balanced", "fixed"]
    # each job keeps its own checkpoint folder (sweep name + job number); LR has one too
    ckpts = [json.loads(p.read_text())["folds"][0]["checkpoint"] for p in runs]
    assert all(ckpts) and len({Path(c).parent for c in ckpts}) == 2
    assert [Path(c).parent.parent.name.split("_", 1)[1] for c in ckpts] == [
        "0_lr_class_balanced", "1_lr_fixed"]


def test_lightning_lr_matches_sklearn(tmp_path):
    from sklearn.linear_model import LogisticRegression
    from sklearn.metrics import roc_auc_score

    from navfail.data.datamodules import NavDataModule
    from navfail.data.simulated import build_sim_table
    from navfail.models import LightningEstimator
    from navfail.sim import SimConfig, simulate
    from navfail.weighting import sample_weights

    cfg = SimConfig.from_dict({"n_episodes": 80})
    table = build_sim_table(simulate(cfg, 0), cfg, n_normal=4000)
    dm = NavDataModule(table, 0, val_fraction=0.0,
                       weight_fn=lambda c, ctx, y: sample_weights("fixed", c, ctx, y))
    dm.setup()
    fit, test = dm.dataset("fit").tensors, dm.dataset("test").tensors
    X, y, w = fit["features"].numpy(), fit["target"].numpy(), fit["weight"].numpy()
    Xt, yt = test["features"].numpy(), test["target"].numpy()
    sk = LogisticRegression(C=1.0, max_iter=1000).fit(X, y, sample_weight=w)
    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate

    with initialize_config_dir(str(ROOT / "configs" / "model"), version_base="1.3"):
        mc = compose("lr")
    est = instantiate(mc, _convert_="all", trainer={"enable_progress_bar": False})
    est.fit(X, y, sample_weight=w)
    a_sk = roc_auc_score(yt, sk.predict_proba(Xt)[:, 1])
    a_lit = roc_auc_score(yt, est.predict_proba(Xt)[:, 1])
    assert abs(a_sk - a_lit) <= 0.005, (a_sk, a_lit)
    # and the same decision boundary, not just the same ranking
    agree = ((sk.predict_proba(Xt)[:, 1] >= 0.5) == (est.predict_proba(Xt)[:, 1] >= 0.5)).mean()
    assert agree > 0.99
    assert np.isfinite(est.predict_proba(Xt)).all()
    assert isinstance(est, LightningEstimator)


def test_summary_counts_every_episode_with_contact():
    from navfail.data.simulated import summarize
    from navfail.sim import SimConfig, simulate

    cfg = SimConfig.from_dict({"n_episodes": 200, "mix": {"dropout": 1.0},
                               "controller": {"k_rep": 0.3, "slow_dist": 0.5,
                                              "stop_dist": 0.0}})
    ep = simulate(cfg, 0)
    s = summarize(ep, cfg)
    any_contact = sum(int((ep.min_distance[ep.episode_slice(k)] < 0.2).any())
                      for k in range(ep.n_episodes))
    assert s["episodes_in_contact"] == any_contact > 0
    assert s["collision_timesteps"] >= s["episodes_in_contact"]


def _same_threshold_as_the_deployment_analysis(args, m, threshold):
    """The reproduction's deployment analysis (section 17) takes train.py's path by the
    same two calls, run_fold on the run's spec then calibrate: it gets the very
    threshold train.py recorded."""
    import os

    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from navfail.calibration import calibrate, check_calibration
    from navfail.data.load import load_table
    from navfail.training.spec import RunSpec

    os.environ.setdefault("NAVFAIL_ROOT", str(ROOT))
    with initialize_config_dir(str(ROOT / "configs"), version_base="1.3"):
        cfg = compose("train", overrides=[*args, "calibration.alpha=0.1"])
    data = OmegaConf.to_container(cfg.data, resolve=True)
    t = load_table(data, int(cfg.seed), cfg.paths.cache_dir)
    sp = m["spec"]
    spec = RunSpec(**{**sp, "params": tuple(tuple(p) for p in sp["params"]),
                      "cost_ratio": None if sp["cost_ratio"] is None
                      else tuple(sp["cost_ratio"])})
    res = spec.run_fold(t, 0, spec.estimator_factory())
    ci = res.extra["cal_idx"]
    got = calibrate(check_calibration(OmegaConf.to_container(cfg.calibration)),
                    res.extra["cal_proba"], t.target[ci], t.cost[ci], t.group[ci], t.levels)
    assert got["threshold"] == pytest.approx(threshold, abs=1e-6)


def test_conformal_calibration_sets_exports_and_refuses(tmp_path, capsys):
    """calibration=crc: each fold's threshold comes from its calibration episodes, is
    recorded in metrics.json and the checkpoint, and travels into the exported monitor;
    an alpha the calibration size cannot certify fails before training (in-process; the
    scripts around it are tested above)."""
    from navfail.checks import ConfigError
    from navfail.monitor.module import load_script
    from navfail.training.export import export_monitor

    args = [*TINY, "model=lr", "weighting=fixed", "fold=0", "model.max_epochs=3",
            "calibration=crc", "calibration.fraction=0.5", "tensorboard=false",
            f"paths.cache_dir={tmp_path}/cache", f"paths.checkpoint_dir={tmp_path}/ckpt"]
    train_in_process([*args, "calibration.alpha=0.1"], tmp_path / "run")
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    fold = m["folds"][0]
    _same_threshold_as_the_deployment_analysis(args, m, fold["threshold"])
    rec = fold["calibration"]
    assert rec["method"] == "crc" and rec["alpha"] == 0.1 and rec["loss"] == "missed_cost"
    assert rec["n_calibration_episodes"] == 16  # half of the 32 training episodes
    assert rec["bound"] <= 0.1 and fold["threshold"] == rec["threshold"]
    assert "CRC alpha 0.1" in capsys.readouterr().out
    if fold["threshold"] >= 1.0:  # a guarantee met by never alerting: not without a word
        with pytest.raises(ConfigError, match="would never alert"):
            export_monitor(fold["checkpoint"], tmp_path / "m.pt")
    mon = load_script(export_monitor(fold["checkpoint"], tmp_path / "m.pt",
                                     allow_silent=True))
    meta = json.loads(mon.metadata)
    assert mon.threshold == meta["threshold"] == fold["threshold"]
    assert meta["calibration"]["alpha"] == 0.1
    assert meta["calibration"]["n_calibration_episodes"] == 16
    with pytest.raises(ConfigError, match=r"below the attainable floor 1/\(n\+1\) = 0\.05882 "
                                          r".* needs at least 99"):
        train_in_process([*args, "calibration.alpha=0.01"], tmp_path / "bad")
    assert not (tmp_path / "ckpt" / "train" / "bad").exists()  # refused before any fit
    # Learn-then-Test: no floor, a p-value at or under delta where it certifies
    ltt = [a.replace("calibration=crc", "calibration=ltt") for a in args]
    train_in_process([*ltt, "calibration.alpha=0.2", "calibration.delta=0.2"],
                     tmp_path / "ltt")
    fold = json.loads((tmp_path / "ltt" / "metrics.json").read_text())["folds"][0]
    rec = fold["calibration"]
    assert rec["method"] == "ltt" and rec["delta"] == 0.2 and fold["threshold"] == (
        rec["threshold"])
    assert rec["p_value"] <= 0.2 or rec["threshold"] == 0.0
    assert "LTT alpha 0.2 with probability 0.8" in capsys.readouterr().out


@pytest.mark.filterwarnings("ignore:.*LeafSpec")  # Lightning 2.x on torch 2.13, not ours
def test_a_plain_trainer_on_the_data_module_gets_what_train_gets():
    """A user's own ``Trainer`` on ``NavDataModule`` + ``LitClassifier`` trains, validates,
    tests and predicts, and with the same seed gives the predictions of the estimator
    ``scripts/train.py`` uses (same batches, scaling and weights)."""
    import lightning as L

    from navfail.data.datamodules import NavDataModule
    from navfail.data.simulated import build_sim_table
    from navfail.models import LightningEstimator
    from navfail.models.lightning import LitClassifier
    from navfail.sim import SimConfig, simulate

    cfg = SimConfig.from_dict({"n_episodes": 60})
    table = build_sim_table(simulate(cfg, 0), cfg, n_normal=3000)
    quiet = {"enable_progress_bar": False, "enable_model_summary": False, "logger": False,
             "enable_checkpointing": False}
    dm = NavDataModule(table, 0, val_fraction=0.15, weighting="adaptive")
    assert dm.batch_size == 1024  # the models' (configs/model/mlp.yaml), not one huge batch
    L.seed_everything(0, verbose=False)
    model = LitClassifier.for_data(dm, "mlp")
    trainer = L.Trainer(max_epochs=3, deterministic=True, **quiet)
    trainer.fit(model, datamodule=dm)
    (tested,) = trainer.test(model, datamodule=dm, verbose=False)
    assert {"test/loss", "test/hsr", "test/cdr", "test/cw_f1", "test/fpr",
            "test/auroc"} <= set(tested)
    assert tested["test/auroc"] > 0.6, tested  # it learned (a chance ranking is 0.5)
    (val,) = trainer.validate(model, datamodule=dm, verbose=False)
    assert np.isfinite(val["val/loss"])
    p = torch.cat(trainer.predict(model, datamodule=dm)).numpy()
    assert p.shape == (len(dm.idx.test),) and ((p >= 0) & (p <= 1)).all()
    from navfail.metrics.evaluation import evaluate

    t = dm.dataset("test").tensors  # trainer.test's metrics are navfail.metrics' on the fold
    ref = evaluate(p, t["target"].numpy(), t["cost"].numpy())
    for name in ("hsr", "cdr", "cw_f1", "fpr"):
        assert tested[f"test/{name}"] == pytest.approx(ref[name], abs=1e-6), name

    # without validation episodes the estimator keeps the last epoch, as a plain Trainer
    # does (with them it restores the epoch of lowest validation loss)
    dm = NavDataModule(table, 0, val_fraction=0.0, weighting="adaptive")
    L.seed_everything(0, verbose=False)
    model = LitClassifier.for_data(dm, "mlp")
    L.Trainer(max_epochs=3, deterministic=True, limit_val_batches=0, **quiet).fit(
        model, datamodule=dm)  # no validation episodes: no validation loop
    x = dm.dataset("test").tensors["features"]
    with torch.inference_mode():
        mine = torch.sigmoid(model.eval()(x)).numpy()
    est = LightningEstimator("mlp", max_epochs=3, patience=0, seed=0, trainer=quiet)
    est.fit_datamodule(NavDataModule(table, 0, val_fraction=0.0, weighting="adaptive"))
    np.testing.assert_allclose(est.predict_proba(x)[:, 1], mine, rtol=0, atol=1e-6)


@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_a_guarantee_that_buys_silence_is_said_and_never_exported(tmp_path, capsys,
                                                                   monkeypatch):
    """CRC at an alpha above the risk of never alerting sets threshold 1: training says so
    per fold and prints no export hint; export refuses the monitor (it could never alert:
    it fails open) unless allow_silent=true. metrics.json is strict JSON."""
    got = train_in_process([*TINY, "model=lr", "weighting=fixed", "calibration=crc",
                            "calibration.alpha=0.5", "tensorboard=false",
                            f"paths.cache_dir={tmp_path}/cache"], tmp_path / "run")
    out = capsys.readouterr().out
    assert all(f["threshold"] >= 1.0 for f in got["folds"])
    assert "is at or above the risk of never alerting" in out
    assert "export with" not in out and "none is exported without allow_silent=true" in out
    json.loads((tmp_path / "run" / "metrics.json").read_text(),
               parse_constant=lambda c: pytest.fail(f"bare {c} in metrics.json"))
    ckpt = got["folds"][0]["checkpoint"]
    code, _, err = script_in_process("export", [f"ckpt={ckpt}", f"out={tmp_path}/m.pt",
                                                f"hydra.run.dir={tmp_path}/e"],
                                     capsys, monkeypatch)
    assert code == 2 and "would never alert (it fails open)" in err, err
    assert not (tmp_path / "m.pt").exists()
    code, _, err = script_in_process("export", [f"ckpt={ckpt}", f"out={tmp_path}/m.pt",
                                                "allow_silent=true",
                                                f"hydra.run.dir={tmp_path}/e2"],
                                     capsys, monkeypatch)
    assert code == 0 and (tmp_path / "m.pt").is_file(), err


@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_the_run_folder_keeps_what_the_console_showed(tmp_path, script_env, capsys,
                                                      monkeypatch):
    """``train.log`` holds what was printed (the folds and the final table), and
    ``summary.md`` the table; no job leaves its log file empty."""
    code, _, err = script_in_process(
        "train", [*TINY, "model=lr", "n_folds=2", "tensorboard=false",
                  f"hydra.run.dir={tmp_path}/run", f"paths.checkpoint_dir={tmp_path}/ckpt"],
        capsys, monkeypatch, script_env)
    assert code == 0, err
    log = (tmp_path / "run" / "train.log").read_text()
    assert "fold 1 (of 0-1)" in log and "missed_cost" in log and "run folder:" in log
    summary = (tmp_path / "run" / "summary.md").read_text()
    assert "hsr" in summary and "+/-" in summary
    code, _, err = script_in_process("simulate", ["data.n_episodes=5",
                                                  f"hydra.run.dir={tmp_path}/sim"],
                                     capsys, monkeypatch, script_env)
    assert code == 0, err
    assert (tmp_path / "sim" / "simulate.log").stat().st_size > 0


def test_run_folders_say_model_and_weighting(tmp_path, script_env, capsys, monkeypatch):
    """A run folder (and its TensorBoard runs) names what ran, not only a time."""
    code, _, err = script_in_process(
        "train", [*TINY, "model=lr", "weighting=fixed", "fold=0", f"paths.log_dir={tmp_path}",
                  f"paths.checkpoint_dir={tmp_path}/ckpt"], capsys, monkeypatch, script_env)
    assert code == 0, err[-2000:]
    (run,) = (tmp_path / "train" / "runs").iterdir()
    assert run.name.endswith("_lr_fixed") and (run / "tensorboard" / "fold_0").is_dir()
