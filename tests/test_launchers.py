"""The launchers' own rules: settings, a failing task, the threads of a task. The same
bytes under every engine: ``tests/test_reproduce.py`` (it shares the quick profile's
store)."""

from __future__ import annotations

import numpy as np
import pytest

from navfail.checks import ConfigError
from navfail.experiments.launchers import LauncherSettings, run_tasks, task_threads


class _Fails:
    name, key = "a task that fails", "fails"

    def __call__(self):
        raise ValueError("bad luck")


class _Works:
    name, key = "a task that works", "works"

    def __call__(self):
        return self.name


def test_a_failing_task_is_named_and_the_others_finish(capsys):
    # in this process; worker processes report through the same Engine.wait
    with pytest.raises(RuntimeError, match=r"1 of 2 tasks failed.*a task that fails: "
                       r"ValueError: bad luck"):
        run_tasks([_Fails(), _Works()], LauncherSettings(workers=1))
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


def test_one_worker_runs_here_more_run_beside_each_other():
    assert not LauncherSettings(workers=1).parallel
    assert LauncherSettings(workers=2).parallel and LauncherSettings(name="ray").parallel
    assert LauncherSettings(workers=0, threads_per_task=1).n_workers() >= 1


def test_task_threads_are_set_and_restored():
    import numba
    import torch

    before = torch.get_num_threads(), numba.get_num_threads()
    with task_threads(1):
        assert torch.get_num_threads() == 1 and numba.get_num_threads() == 1
        assert np.ones(4).sum() == 4
    assert (torch.get_num_threads(), numba.get_num_threads()) == before
