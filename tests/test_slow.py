"""Full-size checks, run with ``pytest -m slow`` (minutes, not part of the default run)."""

import json
import subprocess

import pytest

from tests.conftest import ROOT


def _train(args, tmp_path, env, python, name):
    cmd = [python, str(ROOT / "scripts" / "train.py"), *args, "trainer.enable_progress_bar=false",
           f"hydra.run.dir={tmp_path}/{name}", f"paths.checkpoint_dir={tmp_path}/ckpt"]
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT, timeout=1800)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads((tmp_path / name / "metrics.json").read_text())["aggregate"]


@pytest.mark.slow
def test_lr_weighting_direction_on_the_primary_dataset(tmp_path, script_env, python):
    """The paper's direction: class_balanced < fixed < adaptive in HSR, each at a higher FPR."""
    agg = {w: _train(["model=lr", f"weighting={w}"], tmp_path, script_env, python, w)
           for w in ("class_balanced", "fixed", "adaptive")}
    hsr = [agg[w]["hsr"]["mean"] for w in ("class_balanced", "fixed", "adaptive")]
    fpr = [agg[w]["fpr"]["mean"] for w in ("class_balanced", "fixed", "adaptive")]
    assert hsr[0] < hsr[1] < hsr[2]
    assert fpr[0] < fpr[1] < fpr[2]


@pytest.mark.slow
def test_collision_variant_reports_collision_metrics(tmp_path, script_env, python):
    agg = _train(["data=sim_collision", "model=lr", "weighting=fixed"], tmp_path, script_env,
                 python, "coll")
    # every fold holds collisions, and a cost-weighted LR catches almost all of them
    # (Table 9 of the reproduction: 0.997 on the full data)
    assert agg["collision_recall"]["folds_defined"] == 5
    assert agg["collision_recall"]["mean"] > 0.9
    assert agg["missed_collision_cost"]["mean"] >= 0.0
