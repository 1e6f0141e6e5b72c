"""The reproduction's tasks on every engine that runs on one machine: the same bytes
whether they run here in turn, in local worker processes or on a local Ray cluster."""

from __future__ import annotations

import json

import numpy as np
import pytest

from navfail.checks import ConfigError
from navfail.data import cache
from navfail.experiments.launchers import LauncherSettings, run_tasks, task_threads
from tests.conftest import ROOT, run_script

#: cross-validations of five weightings (the LR's ablation) and the closed loop, which
#: reads none and runs as a task of its own
ANALYSES = "analysis=[ablation,closed_loop]"


def _run(tmp, *launcher: str) -> dict:
    code, out, err = run_script("reproduce", ["profile=quick", ANALYSES, *launcher,
                                              f"hydra.run.dir={tmp / 'a'}"],
                                {"NAVFAIL_CACHE_DIR": str(tmp / "cache"),
                                 "NAVFAIL_ROOT": str(ROOT)})
    assert code == 0, err[-3000:]
    return {"out": out, "tmp": tmp}


def _stored(tmp) -> dict:
    """Every stored cross-validation's arrays (bytes) and each result's tables and facts
    (the run times left out: they are the only thing that may differ)."""
    runs = {}
    for f in sorted((tmp / "cache" / "reproduce" / "runs").glob("*.npz")):
        arrays, _ = cache.load(f)
        runs[f.name] = {k: v.tobytes() for k, v in arrays.items()}
    results = json.loads((tmp / "a" / "results.json").read_text())
    return {"runs": runs, "results": {n: {"tables": r["tables"], "facts": r.get("facts")}
                                      for n, r in results.items()}}


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("serial"), "launcher.workers=1")


def test_local_workers_store_the_same_bytes_as_one_process(serial, tmp_path):
    local = _run(tmp_path, "launcher.workers=2")
    assert "tasks on local (2 worker processes" in local["out"]
    assert "in this process" in serial["out"]
    a, b = _stored(serial["tmp"]), _stored(tmp_path)
    assert len(a["runs"]) == 5 and a == b
    # the workers computed every cross-validation: the analysis found them all stored
    assert "analysis closed_loop" in local["out"]


def test_a_local_ray_cluster_stores_the_same_bytes(serial, tmp_path):
    pytest.importorskip("ray", reason="the [cluster] extra (installed by the dev install)")
    ray_run = _run(tmp_path, "launcher=ray", "launcher.num_cpus=2")
    assert "tasks on ray (a local Ray cluster" in ray_run["out"]
    assert _stored(serial["tmp"]) == _stored(tmp_path)


def test_a_rerun_computes_only_what_is_missing(serial, tmp_path):
    import shutil

    shutil.copytree(serial["tmp"] / "cache", tmp_path / "cache")
    runs = sorted((tmp_path / "cache" / "reproduce" / "runs").glob("*.npz"))
    runs[0].unlink()  # as if its worker had been killed before it stored it
    for f in (tmp_path / "cache" / "reproduce" / "analyses").glob("ablation-*.json"):
        f.unlink()
    again = _run(tmp_path, "launcher.workers=1")
    assert again["out"].count("[reproduce]   1/1 ") == 1
    assert _stored(serial["tmp"]) == _stored(tmp_path)


class _Fails:
    cost, name = 1.0, "a task that fails"

    def __call__(self):
        raise ValueError("bad luck")


class _Works:
    cost, name = 2.0, "a task that works"

    def __call__(self):
        return self.name


def test_a_failing_task_is_named_and_the_others_finish(capsys):
    with pytest.raises(RuntimeError, match=r"1 of 2 tasks failed.*a task that fails: "
                       r"ValueError: bad luck"):
        run_tasks([_Fails(), _Works()], LauncherSettings(workers=2))
    assert "a task that works" in capsys.readouterr().out


@pytest.mark.parametrize(("over", "message"), [
    ({"name": "dask"}, "launcher.name: unknown 'dask'; allowed: local, ray, submitit"),
    ({"workers": -1}, "launcher.workers: must be an integer >= 0"),
    ({"threads_per_task": 0}, "launcher.threads_per_task: must be an integer >= 1"),
    ({"cluster": "pbs"}, "launcher.cluster: unknown 'pbs'; allowed: slurm, local"),
    ({"worker": 2}, "launcher.worker: unknown setting"),
])
def test_launcher_settings_are_checked(over, message):
    with pytest.raises(ConfigError, match=message):
        LauncherSettings.from_dict(over)


def test_task_threads_are_set_and_restored():
    import torch

    before = torch.get_num_threads()
    with task_threads(1):
        assert torch.get_num_threads() == 1
        x = np.ones(4)
        assert x.sum() == 4
    assert torch.get_num_threads() == before
