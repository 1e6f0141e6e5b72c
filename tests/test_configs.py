"""The real Hydra configs compose and build what they describe."""

import os

import numpy as np
import pytest
import yaml
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from navfail.data.load import load_table
from navfail.weighting import SCHEMES, weight_fn_from_config
from tests.conftest import ROOT, config_dir


def _compose(*overrides):
    with initialize_config_dir(str(ROOT / "configs"), version_base="1.3"):
        return compose("simulate", overrides=list(overrides))


@pytest.mark.parametrize("scheme", SCHEMES)
def test_weighting_configs_compose_and_weight(scheme):
    with initialize_config_dir(str(ROOT / "configs" / "weighting"), version_base="1.3"):
        cfg = compose(scheme)
    fn = weight_fn_from_config(OmegaConf.to_container(cfg))
    c = np.array([0.0, 1.0, 5.0, 25.0])
    w = fn(c, np.full((4, 3), 0.5), (c > 0).astype(int))
    assert w.mean() == pytest.approx(1.0)


def test_bad_weighting_config_fails_early():
    with pytest.raises(ValueError, match="lam: must be a finite number >= 0"):
        weight_fn_from_config({"scheme": "fixed", "params": {"lam": -1}})
    with pytest.raises(ValueError, match="scheme: unknown"):
        weight_fn_from_config({"scheme": "heavy"})


def test_uci_config_builds_the_table():
    cfg = _compose("data=uci")
    t = load_table(OmegaConf.to_container(cfg.data, resolve=True), 0, None)
    assert t.features.shape == (5442, 20)


def test_sim_config_builds_the_table(tmp_path):
    cfg = _compose("data.n_episodes=20", "data.windows.n_normal=500")
    t = load_table(OmegaConf.to_container(cfg.data, resolve=True), 0, tmp_path)
    assert t.features.shape[1] == 21 and (t.target == 0).sum() == 500
    with pytest.raises(ValueError, match=r"data\.windows\.stride"):
        bad = OmegaConf.to_container(_compose("data.windows.stride=0").data, resolve=True)
        load_table(bad, 0, tmp_path)
    with pytest.raises(ValueError, match=r"data\.kind: unknown 'lidar'"):
        load_table({"kind": "lidar"}, 0, None)


@pytest.mark.parametrize("name", ["train", "reproduce", "closed_loop", "export", "simulate",
                                  "replay", "import_bag"])
def test_every_job_config_composes_and_builds_what_it_names(name):
    """Each script's config composes with the Hydra compose API (no interpreter start);
    every model and weighting it names instantiates, and its data configs validate."""
    from navfail.models.factory import estimator_factory
    from navfail.sim import SimConfig

    os.environ.setdefault("NAVFAIL_ROOT", str(ROOT))  # the study's configs search configs/
    with initialize_config_dir(str(config_dir(name)), version_base="1.3"):
        cfg = OmegaConf.to_container(compose(name), resolve=False)
    models = (cfg.get("models") or {}) | ({"model": cfg["model"]} if "model" in cfg else {})
    named = cfg.get("weightings") or {}
    if isinstance(named, list):  # the closed loop lists scheme names (their yaml defaults)
        named = {w: {"scheme": w} for w in named}
    weightings = named | ({"weighting": cfg["weighting"]} if "weighting" in cfg else {})
    for m in models.values():
        estimator_factory(m)()  # refuses an unknown setting or a target not allow-listed
    for w in weightings.values():
        weight_fn_from_config(w)
    data = cfg.get("data") or {}
    for d in ([data] if "kind" in data else list(data.values())):
        if d.get("kind", "sim") == "sim":
            SimConfig.from_dict(d)
    if name in ("train", "reproduce"):
        assert models and weightings


def test_every_model_option_instantiates():
    from navfail.models.factory import estimator_factory

    for f in sorted((ROOT / "configs" / "model").glob("*.yaml")):
        with initialize_config_dir(str(ROOT / "configs"), version_base="1.3"):
            cfg = compose("train", overrides=[f"model={f.stem}"])
        est = estimator_factory(OmegaConf.to_container(cfg.model, resolve=True))()
        assert hasattr(est, "fit") and hasattr(est, "predict_proba"), f.stem


def test_data_sources_share_one_label_rule_and_one_window_block():
    """The label rule and the window settings are written once (the ``labels`` and
    ``windows`` groups) and reach every data source through its defaults."""
    from navfail.cli import data_config

    labels = yaml.safe_load((ROOT / "configs" / "labels" / "default.yaml").read_text())
    windows = yaml.safe_load((ROOT / "configs" / "windows" / "default.yaml").read_text())
    for name in ("sim", "sim_collision", "logs"):
        d = data_config(name, ROOT / "configs")
        assert d["labels"] == labels and d["windows"] == windows, name
    for f in (ROOT / "configs" / "data").glob("*.yaml"):
        raw = yaml.safe_load(f.read_text())
        assert "windows" not in raw and "labels" not in raw, f.name
