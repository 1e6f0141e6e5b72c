"""Tree ensembles as monitors: the checkpoint, one ONNX graph from raw windows to an
alert, parity with the library's own predict_proba, and the fail-safe."""

import json

import numpy as np
import pytest
import torch

from navfail.checks import ConfigError
from tests.test_monitor import _edge_windows


@pytest.fixture(scope="module")
def fold():
    from navfail.data.simulated import build_sim_table
    from navfail.sim import SimConfig, simulate

    cfg = SimConfig.from_dict({"n_episodes": 60})
    return build_sim_table(simulate(cfg, 0), cfg, n_normal=1500)


def _trained(table, model, tmp):
    """A fold of ``model`` fitted and its tree checkpoint written: (result, checkpoint)."""
    from navfail.training.monitors import save_tree_checkpoint
    from navfail.training.spec import RunSpec

    cfg = {"xgb": {"_target_": "navfail.models.XGBoostEstimator", "n_estimators": 60,
                   "max_depth": 6, "n_jobs": 1},
           "rf": {"_target_": "navfail.models.RandomForestEstimator", "n_estimators": 30,
                  "max_depth": 10, "n_jobs": 1}}[model]
    spec = RunSpec.build(data="sim", table=table, model=model, model_cfg=cfg,
                         scheme="fixed", params={"lam": 2.0})
    res = spec.run_fold(table, 0)
    return res, save_tree_checkpoint(spec, res, tmp / model)


@pytest.fixture(scope="module")
def xgb_monitor(fold, tmp_path_factory):
    """An XGBoost fold trained, checkpointed and exported once for the tests below."""
    from navfail.training.export import export_monitor

    tmp = tmp_path_factory.mktemp("trees")
    res, ckpt = _trained(fold, "xgb", tmp)
    return res, ckpt, export_monitor(ckpt, tmp / "xgb.monitor.onnx", fmt="onnx")


@pytest.mark.parametrize("model", ["xgb", pytest.param("rf", marks=pytest.mark.slow)])
def test_a_tree_monitor_matches_its_library_on_ten_thousand_edge_windows(fold, model,
                                                                         tmp_path,
                                                                         xgb_monitor):
    from navfail.features import FeatureExtractor
    from navfail.monitor.formats import onnx_session
    from navfail.monitor.inputs import clean_array
    from navfail.training.export import export_monitor

    if model == "xgb":
        res, ckpt, out = xgb_monitor
    else:
        res, ckpt = _trained(fold, model, tmp_path)
        out = export_monitor(ckpt, tmp_path / f"{model}.monitor.onnx", fmt="onnx")
    est = res.extra["estimator"]
    assert ckpt.endswith(".trees.onnx")
    sess, meta = onnx_session(out)
    assert meta["arch"] == model and meta["window"] == 10
    x = _edge_windows(fold.raw[res.test_idx])
    p, alert = sess.run(None, {"raw": x})
    assert p.shape == (10_000,) and alert.dtype == bool
    # the library on the navfail features of the same cleaned windows, the fold's scaler
    max_range = meta["feature_config"]["max_range"]
    clean = clean_array(x.reshape(-1, x.shape[2]), max_range).reshape(x.shape)
    fx = FeatureExtractor(**meta["feature_config"])
    with torch.no_grad():
        feats = fx(torch.from_numpy(clean)).numpy()
    dm = res.extra["datamodule"]
    z = dm.feature_scaler.transform(feats)
    ref = est.predict_proba(z)[:, 1]
    gap = np.abs(p - ref)
    assert gap.max() <= 1e-5, (gap.max(), int((gap > 1e-5).sum()))
    assert np.array_equal(alert, p >= meta["threshold"])


def test_a_tree_monitor_fails_safe_and_refuses_other_formats(fold, tmp_path, xgb_monitor):
    from navfail.monitor.formats import onnx_session
    from navfail.training.export import export_monitor

    res, ckpt, _ = xgb_monitor
    out = export_monitor(ckpt, tmp_path / "m.monitor.onnx", fmt="onnx",
                         threshold=0.7)
    sess, meta = onnx_session(out)
    assert meta["threshold"] == 0.7 and meta["calibration"]["method"] == "set at export"
    x = np.repeat(fold.raw[res.test_idx][:1], 3, axis=0).astype(np.float32)
    x[0, 4, 0] = np.nan        # a pose that is not a number
    x[1, 2, 6] = -1.0          # a negative range
    p, alert = sess.run(None, {"raw": x})
    assert p[0] == 1.0 and p[1] == 1.0 and alert[0] and alert[1]
    assert 0.0 <= p[2] < 1.0
    with pytest.raises(ConfigError, match="exports as onnx only"):
        export_monitor(ckpt, tmp_path / "m.pt", fmt="torchscript")
    stray = tmp_path / "x.trees.onnx"
    stray.write_bytes(b"not onnx")
    with pytest.raises(ConfigError, match="not a readable ONNX tree checkpoint"):
        export_monitor(stray, tmp_path / "y.monitor.onnx", fmt="onnx")


def test_training_writes_tree_checkpoints_that_carry_the_fold_metrics(tmp_path):
    from navfail.monitor.trees import read_tree_checkpoint
    from tests.conftest import train_in_process

    got = train_in_process(["data.n_episodes=40", "data.windows.n_normal=800", "model=xgb",
                            "model.n_estimators=20", "weighting=class_balanced", "fold=1",
                            "tensorboard=false", f"paths.cache_dir={tmp_path / 'cache'}"],
                           tmp_path / "run")
    ckpt = got["folds"][0]["checkpoint"]
    assert ckpt.endswith("fold_1/best.trees.onnx")
    _, record = read_tree_checkpoint(ckpt)
    assert record["metrics"]["hsr"] == pytest.approx(got["folds"][0]["hsr"])
    assert record["fold"] == 1 and record["arch"] == "xgb"
    json.dumps(record)  # plain data


@pytest.mark.parametrize("model", ["xgb", pytest.param("rf", marks=pytest.mark.slow)])
def test_the_compiled_walk_scores_the_files_ensemble_as_onnx_runtime(fold, model, tmp_path,
                                                                      xgb_monitor):
    """The streaming scorer's compiled walk of the file's own ensemble gives ONNX
    Runtime's probability on 10,000 edge-case windows and on features that sit exactly on
    split thresholds; a feature that is not a number goes to ONNX Runtime."""
    from navfail.features import FeatureExtractor
    from navfail.monitor.inputs import clean_array
    from navfail.monitor.meta import FoldScalers
    from navfail.monitor.trees import TreeScorer, load_tree_monitor
    from navfail.training.export import export_monitor

    if model == "xgb":
        res, _, out = xgb_monitor
    else:
        res, ckpt = _trained(fold, model, tmp_path)
        out = export_monitor(ckpt, tmp_path / "rf.monitor.onnx", fmt="onnx")
    graph, meta = load_tree_monitor(out)
    scorer = TreeScorer(graph, FoldScalers.from_dict(meta["scalers"], "scalers"))
    assert scorer.compiled
    x = _edge_windows(fold.raw[res.test_idx])
    clean = clean_array(x.reshape(-1, x.shape[2]), 5.0).reshape(x.shape)
    with torch.no_grad():
        feats = FeatureExtractor(**meta["feature_config"])(torch.from_numpy(clean)).numpy()
    got = np.array([scorer(f) for f in feats.astype(np.float64)])
    ref = np.array([scorer.library(f) for f in feats.astype(np.float64)])
    assert np.abs(got - ref).max() <= 1e-6
    # standardised features exactly on the ensemble's own thresholds: "<" against "<="
    plain = FoldScalers.from_dict({**meta["scalers"], "feature_mean": [0.0] * 21,
                                   "feature_std": [1.0] * 21}, "scalers")
    unit = TreeScorer(graph, plain)
    ens = unit.walk
    inner = ens.nodes[:, 1] != np.arange(len(ens.nodes))
    rng = np.random.default_rng(1)
    for _ in range(300):
        z = rng.standard_normal(21)
        for f in range(21):
            on = ens.thresholds[inner & (ens.nodes[:, 0] == f)]
            if len(on) and rng.random() < 0.7:
                z[f] = on[rng.integers(len(on))]
        assert abs(unit(z) - unit.library(z)) <= 1e-6
    z[3] = np.nan
    assert np.isnan(ens(z, unit.scale)) and unit(z) == unit.library(z)


def test_a_tree_monitor_streams(fold, tmp_path, xgb_monitor):
    """StreamingMonitor runs a tree monitor file step by step (incremental features, the
    file's own ensemble) and agrees with the whole-window graph."""
    from navfail.monitor.formats import onnx_session
    from navfail.monitor.streaming import StreamingMonitor

    res, _, out = xgb_monitor
    sess, _ = onnx_session(out)
    windows = fold.raw[res.test_idx][:300].astype(np.float32)
    batch = sess.run(None, {"raw": windows})[0]
    stream = StreamingMonitor(out)
    got = []
    for w in windows:
        stream.reset()
        for row in w:
            p = stream.push(row)
        assert p.ready
        got.append(p.probability)
    gap = np.abs(np.array(got) - batch)
    # features from the incremental statistics round differently from the graph's: a
    # split may move, so a few windows may differ by one tree's share
    assert np.median(gap) < 1e-6 and (gap > 1e-4).mean() <= 0.01, (gap > 1e-4).sum()
    with pytest.raises(ConfigError, match="no such file"):
        StreamingMonitor(tmp_path / "none.onnx")


def test_a_checkpoint_whose_ensemble_reads_other_features_than_its_record_is_refused(
        fold, tmp_path, xgb_monitor):
    """An ensemble of 20 features under a record of 21 (or a scaler of another width) is
    refused at export and at load, naming the parts that disagree: such a monitor would
    score every clean window wrongly and alert without a word."""
    from xgboost import XGBClassifier

    from navfail.monitor.streaming import StreamingMonitor
    from navfail.monitor.trees import read_tree_checkpoint, write_tree_checkpoint
    from navfail.training.export import export_monitor

    _, ckpt, out = xgb_monitor
    _, record = read_tree_checkpoint(ckpt)
    narrow = XGBClassifier(n_estimators=5, max_depth=3).fit(fold.features[:, :20],
                                                             fold.target)
    bad = write_tree_checkpoint(tmp_path / "bad.trees.onnx", narrow, 20, record)
    with pytest.raises(ConfigError, match=r"disagree on the number of features \(the "
                                          r"record's feature_names 21, .*the ensemble's "
                                          r"input 20\)"):
        export_monitor(bad, tmp_path / "bad.monitor.onnx", fmt="onnx")
    assert not (tmp_path / "bad.monitor.onnx").exists()
    # a monitor file whose scaler was cut by hand: refused when it is loaded
    import onnx

    m = onnx.load(str(out))
    for e in m.metadata_props:
        if e.key == "navfail.json":
            info = json.loads(e.value)
            info["scalers"]["feature_mean"] = info["scalers"]["feature_mean"][:20]
            e.value = json.dumps(info)
    onnx.save(m, str(tmp_path / "cut.monitor.onnx"))
    with pytest.raises(ConfigError, match="the scaler's feature_mean 20"):
        StreamingMonitor(tmp_path / "cut.monitor.onnx")


@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_a_tree_checkpoint_exports_without_naming_its_format_and_is_no_monitor(
        tmp_path, xgb_monitor, capsys, monkeypatch):
    """A tree checkpoint has one format: ``scripts/export.py ckpt=best.trees.onnx`` picks
    ONNX and writes ``best.monitor.onnx``; streaming the checkpoint itself names the
    export command that makes its monitor."""
    import shutil

    from navfail.monitor.streaming import StreamingMonitor
    from tests.conftest import script_in_process

    _, ckpt, _ = xgb_monitor
    here = tmp_path / "best.trees.onnx"
    shutil.copyfile(ckpt, here)
    code, _, err = script_in_process("export", [f"ckpt={here}",
                                                  f"hydra.run.dir={tmp_path / 'run'}"],
                                       capsys, monkeypatch)
    assert code == 0, err
    assert (tmp_path / "best.monitor.onnx").is_file()
    with pytest.raises(ConfigError, match=r"is a tree checkpoint, not a monitor; make its "
                                          r"monitor with scripts/export.py ckpt="):
        StreamingMonitor(here)
