"""Hand rules as models: their scores, their settings, and the whole path of a learned
model (cross-validation, checkpoint, every monitor format, streaming)."""

import numpy as np
import pytest
import torch
from sklearn.metrics import roc_auc_score

from navfail.checks import ConfigError
from navfail.features import FEATURE_NAMES
from navfail.models.rules import RuleEstimator
from navfail.training.spec import RunSpec
from tests.conftest import ROOT, train_in_process

RULE_CONFIGS = ("rule_clearance", "rule_clearance_window", "rule_ttc", "rule_deviation",
                "rule_any")


def _model_cfg(name: str, **over) -> dict:
    import yaml

    return yaml.safe_load((ROOT / "configs" / "model" / f"{name}.yaml").read_text()) | over


@pytest.fixture(scope="module")
def table():
    from navfail.data.simulated import build_sim_table
    from navfail.sim import SimConfig, simulate

    cfg = SimConfig.from_dict({"n_episodes": 40})
    return build_sim_table(simulate(cfg, 0), cfg, n_normal=800)


def _fold(table, name: str, **over):
    spec = RunSpec.build(data="sim", table=table, model=name, model_cfg=_model_cfg(name, **over),
                         scheme="class_balanced")
    return spec.run_fold(table, 0)


def _feature(table, idx, name):
    return table.features[idx, FEATURE_NAMES.index(name)].astype(np.float64)


def test_a_rule_alerts_exactly_past_its_limit_and_ranks_by_its_quantity(table):
    res = _fold(table, "rule_clearance", distance_m=1.1)
    clearance = _feature(table, res.test_idx, "min_range_current")
    # through the fold's standardisation and back: the limit in metres
    far = np.abs(clearance - 1.1) > 1e-4
    assert np.array_equal((res.proba >= 0.5)[far], (clearance < 1.1)[far])
    assert (res.proba >= 0.5).any() and (res.proba < 0.5).any()
    # the score is monotone in the clearance: the same AUROC as the clearance itself
    assert res.metrics["auroc"] == pytest.approx(roc_auc_score(res.target, -clearance),
                                                 abs=1e-4)


def test_the_window_rule_reads_the_windows_smallest_clearance(table):
    """rule_clearance_window alerts exactly where the window's smallest clearance is
    below its limit: memory the current-clearance rule lacks."""
    res = _fold(table, "rule_clearance_window", distance_m=1.1)
    smallest = _feature(table, res.test_idx, "min_range_min")
    far = np.abs(smallest - 1.1) > 1e-4
    assert np.array_equal((res.proba >= 0.5)[far], (smallest < 1.1)[far])
    now = _fold(table, "rule_clearance", distance_m=1.1)
    assert ((res.proba >= 0.5) >= (now.proba >= 0.5)).all()  # never later than the rule
    assert ((res.proba >= 0.5) > (now.proba >= 0.5)).any()


def test_time_to_collision_and_any_follow_their_definitions(table):
    ttc_res = _fold(table, "rule_ttc", ttc_s=3.0)
    i = ttc_res.test_idx
    clearance = _feature(table, i, "min_range_current")
    closing = np.maximum(-_feature(table, i, "min_range_trend"), 1e-6)
    ttc = np.clip((clearance - 0.2) / closing, 0.0, 10.0)
    expected = 1.0 / (1.0 + np.exp(-(3.0 - ttc)))
    assert np.abs(ttc_res.proba - expected).max() < 1e-4
    any_res = _fold(table, "rule_any")
    deviation = _feature(table, i, "path_deviation")
    margin = np.max([(0.8 - clearance) / 0.5, 2.0 - ttc, (deviation - 1.5) / 0.5], axis=0)
    sure = np.abs(margin) > 1e-3
    assert np.array_equal((any_res.proba >= 0.5)[sure], (margin > 0)[sure])


@pytest.mark.parametrize("settings, field", [
    ({"rule": "nearest"}, "model.rule"),
    ({"distance_m": -1.0}, "model.distance_m"),
    ({"ttc_s": 3.0, "ttc_cap_s": 2.0}, "model.ttc_cap_s"),
    ({"scale_m": 0.0}, "model.scale_m"),
    ({"arch": "mlp"}, "model.arch"),
])
def test_rule_settings_are_checked_before_any_data(settings, field):
    from navfail.models.factory import estimator_factory

    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        estimator_factory(_model_cfg("rule_any", **settings))


def test_a_rule_that_reads_a_missing_feature_names_it():
    from navfail.data.uci import UCI_FEATURE_NAMES

    X = np.zeros((4, len(UCI_FEATURE_NAMES)))
    RuleEstimator("clearance").fit(X, feature_names=UCI_FEATURE_NAMES)  # ring_min
    with pytest.raises(ConfigError, match="'path_deviation'"):
        RuleEstimator("deviation").fit(X, feature_names=UCI_FEATURE_NAMES)
    with pytest.raises(ConfigError, match="'min_range_trend'"):
        RuleEstimator("ttc").fit(X, feature_names=UCI_FEATURE_NAMES)


@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_a_rule_trains_exports_to_every_format_and_streams(tmp_path, table):
    from navfail.monitor.formats import load_program, onnx_session
    from navfail.monitor.module import load_script
    from navfail.monitor.streaming import StreamingMonitor
    from navfail.training.export import export_monitor

    got = train_in_process(["data.n_episodes=40", "data.windows.n_normal=800",
                            "model=rule_any", "weighting=class_balanced", "fold=0",
                            "tensorboard=false", f"paths.cache_dir={tmp_path / 'cache'}"],
                           tmp_path / "run")
    ckpt = got["folds"][0]["checkpoint"]
    assert ckpt and got["folds"][0]["auroc"] > 0.5
    res = _fold(table, "rule_any")
    raw = table.raw[res.test_idx]
    pt = export_monitor(ckpt, tmp_path / "m.monitor.pt")
    p = load_script(pt)(torch.from_numpy(raw))[0].numpy()
    # the exported monitor computes the features from raw windows, as the table did
    assert np.abs(p - res.proba).max() < 1e-5
    sess, _ = onnx_session(export_monitor(ckpt, tmp_path / "m.monitor.onnx", fmt="onnx"))
    assert np.abs(sess.run(None, {"raw": raw})[0] - p).max() < 1e-5
    prog, _ = load_program(export_monitor(ckpt, tmp_path / "m.monitor.pt2", fmt="export"))
    with torch.no_grad():
        assert np.abs(prog(torch.from_numpy(raw))[0].numpy() - p).max() < 1e-5
    stream = StreamingMonitor(pt)
    for row in raw[0]:
        out = stream.push(row)
    assert out.ready and out.probability == pytest.approx(float(p[0]), abs=1e-5)
