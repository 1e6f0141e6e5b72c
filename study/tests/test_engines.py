"""Same results whatever the engine: the reproduction's tasks on local worker processes and
on a local Ray cluster, and Hydra sweeps of ``scripts/train.py`` on submitit's local
executor and on Ray. The Ray tests share one local 2-CPU cluster started here, so its
worker processes start (and import navfail) once."""

from __future__ import annotations

import json
import re

import pytest

from study.tests.test_reproduce import _stored_runs, _tables, reproduce_here
from tests.conftest import CHILD_THREADS, ROOT, script_in_process, train_in_process
from tests.test_logs import SMALL

#: the engine matrix: in .ci/run (make test-all), not make test
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def ray_here(tmp_path_factory):
    """A local 2-CPU Ray cluster started in this process (``ray.init``); the launcher and
    the sweep find it running and use it. Its workers get this process's thread share
    the project root and a cache folder of their own."""
    ray = pytest.importorskip("ray", reason="the [cluster] extra (installed by the dev install)")
    with pytest.MonkeyPatch.context() as mp:  # what the cluster's processes inherit
        for k, v in {**CHILD_THREADS, "NAVFAIL_ROOT": str(ROOT),
                     "NAVFAIL_CACHE_DIR": str(tmp_path_factory.mktemp("ray_cache"))}.items():
            mp.setenv(k, v)
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
                 configure_logging=False)
    yield ray
    ray.shutdown()


def _launcher(which, request):
    if which == "ray":
        request.getfixturevalue("ray_here")
        return ["launcher=ray"]
    return ["launcher.workers=2"]


@pytest.mark.parametrize("which", ["local_2_workers", "ray"])
def test_every_launcher_stores_the_same_bytes(which, request, quick, tmp_path, script_env,
                                              capsys, monkeypatch):
    """The quick profile's ablation (five cross-validations) and closed loop (a task of
    its own) on two local workers, the ablation on a local 2-CPU Ray cluster: every
    stored array and every table as the quick profile computed them in one process."""
    ray = which == "ray"
    # the closed loop's task is one engine's path like any other: on local workers only,
    # to keep the suite short
    names = ["ablation"] if ray else ["ablation", "closed_loop"]
    r = reproduce_here([f"analysis=[{','.join(names)}]", *_launcher(which, request)],
                       tmp_path / "a", script_env, capsys, monkeypatch)
    assert r.returncode == 0, r.stderr[-3000:]
    engine = "a local Ray cluster" if ray else "2 worker processes"
    assert f"({engine}, 1 thread(s) each)" in r.stdout
    assert ray or "analysis closed_loop: " in r.stdout  # a worker computed it
    ours = _stored_runs(tmp_path / "cache")
    theirs = _stored_runs(quick["cache"])
    assert len(ours) == 5 and ours == {k: theirs[k] for k in ours}
    assert _tables(tmp_path / "a", names) == _tables(quick["out"], names)
    # the workers' log records reach the run's log file, as when this process fits
    fitted = re.findall(r"\] - (\S+) fold 0: fit", (tmp_path / "a" / "reproduce.log").read_text())
    assert len(fitted) == 5 and all(f.startswith("sim/") for f in fitted), fitted


def _sweep_matches_a_run_here(launcher, exported, tmp_path, script_env, capsys,
                              monkeypatch):
    """Two training jobs through ``launcher`` (the sweep's own process is this one); the
    fixed-weighting job gives what the same run gives here (same seed, same bytes)."""
    sweep = tmp_path / "sweep"
    code, _, err = script_in_process(
        "train", ["-m", *launcher, f"hydra.sweep.dir={sweep}", "data=logs",
                  f"data.path={exported}", *SMALL, "fold=0",
                  "weighting=class_balanced,fixed"], capsys, monkeypatch, script_env)
    assert code == 0, err[-2000:]
    # each job's folder: <job number>_<model>_<weighting>
    res = [json.loads(next(sweep.glob(f"{k}_*")).joinpath("metrics.json").read_text())
           for k in (0, 1)]
    assert [x["weighting"]["scheme"] for x in res] == ["class_balanced", "fixed"]
    here = train_in_process(["data=logs", f"data.path={exported}", *SMALL, "fold=0",
                             "weighting=fixed", "tensorboard=false",
                             f"paths.cache_dir={tmp_path / 'cache'}"], tmp_path / "here")
    assert res[1]["folds"][0]["hsr"] == here["folds"][0]["hsr"]
    assert res[1]["folds"][0]["fpr"] == here["folds"][0]["fpr"]


def test_submitit_local_sweep(exported, tmp_path, script_env, capsys, monkeypatch):
    """hydra-submitit-launcher's local executor (the same launcher family that submits
    to SLURM as submitit_slurm)."""
    _sweep_matches_a_run_here(["hydra/launcher=submitit_local",
                               "hydra.launcher.timeout_min=10"],
                              exported, tmp_path, script_env, capsys, monkeypatch)


def test_ray_sweep(ray_here, exported, tmp_path, script_env, capsys, monkeypatch):
    """Ray tasks on the local 2-CPU cluster (``hydra/launcher=ray``, navfail's Hydra
    plugin, which starts one with ``hydra.launcher.ray.init.*`` when none runs)."""
    _sweep_matches_a_run_here(["hydra/launcher=ray", "hydra.launcher.ray.init.num_cpus=2"],
                              exported, tmp_path, script_env, capsys, monkeypatch)
