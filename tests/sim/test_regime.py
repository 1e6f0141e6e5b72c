"""The full-size datasets land in the paper's regime (the written targets)."""

import numpy as np
import pytest

from navfail.data.simulated import summarize
from navfail.sim import SimConfig, simulate
from study.paper import COLLISION_DATASET, PRIMARY_DATASET


def test_primary_dataset_matches_paper_regime():
    cfg = SimConfig.from_dict({"n_episodes": 2000})
    s = summarize(simulate(cfg, 0), cfg)
    ref = PRIMARY_DATASET
    assert 0.7 * ref["timesteps"] <= s["timesteps"] <= 1.3 * ref["timesteps"]
    for k in ("path_deviation", "near_miss"):
        ratio = s["shares"][k] / ref["shares"][k]
        assert 1 / 1.5 <= ratio <= 1.5, (k, s["shares"][k])
    assert s["shares"]["collision"] < 0.0005


def test_collision_dataset_matches_paper_regime():
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from tests.conftest import ROOT

    with initialize_config_dir(str(ROOT / "configs"), version_base="1.3"):
        c = compose("simulate", overrides=["data=sim_collision"])
    cfg = SimConfig.from_dict(OmegaConf.to_container(c.data, resolve=False))
    assert cfg.n_episodes == COLLISION_DATASET["episodes"]
    for seed in (0, 1):
        s = summarize(simulate(cfg, seed), cfg)
        share = s["episodes_in_contact"] / s["episodes"]
        assert 0.12 <= share <= 0.25, (seed, share)
        assert s["shares"]["collision"] > 0
        assert np.isclose(sum(s["shares"].values()), 1.0)


def test_calibration_script_measures_and_judges_by_its_written_rules():
    """The calibration rules' pieces (study.sim_calibration) on a small
    dataset: the label statistics they read, the written bounds and the loss they rank
    settings by (the full grids take minutes)."""
    from study import sim_calibration as mod

    m = mod.measure({"n_episodes": 200, "controller.k_rep": 2.5})
    assert set(m) == {"timesteps", "pd", "nm", "col", "event_steps", "in_event",
                      "failure_windows"}
    assert 0 < m["pd"] < 100 and 0 < m["nm"] < 100 and 0 <= m["in_event"] <= 1
    assert mod.inside(m) is False  # 200 episodes are far below the paper's timesteps
    assert mod.inside(dict(m, timesteps=1_000_000, pd=2.89, nm=2.06, col=0.0))
    assert mod.loss(dict(m, pd=2.89, nm=2.06, in_event=0.5)) == pytest.approx(0.0, abs=1e-12)
    assert mod.loss(dict(m, pd=2.89 * 1.5, nm=2.06, in_event=0.5)) == pytest.approx(1.0)
    assert "T=" in mod.line(m)
