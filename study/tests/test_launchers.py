"""The launchers' own rules: settings, a failing task, the threads of a task, the Ray
engine's start, join and shutdown (a stand-in for Ray). The same bytes under every
engine: ``study/tests/test_engines.py`` (against the quick profile's store)."""

from __future__ import annotations

import sys
import types

import numpy as np
import pytest

from navfail.checks import ConfigError
from study.launchers import LauncherSettings, run_tasks, task_threads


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


def test_the_ray_engine_starts_a_local_cluster_or_joins_one(monkeypatch):
    """Without a running cluster the engine starts a local one of ``num_cpus`` (no
    dashboard) and shuts it down when done; with ``address`` it joins that cluster; with
    one running it uses it and leaves it running (a stand-in for ``ray``: the real one
    is started by the tests above)."""
    from study.launchers import RayEngine

    calls = []
    fake = types.SimpleNamespace(
        is_initialized=lambda: running[0],
        init=lambda **kw: calls.append(("init", kw)),
        shutdown=lambda: calls.append(("shutdown", {})),
        remote=lambda **kw: (lambda f: f))
    monkeypatch.setitem(sys.modules, "ray", fake)
    # the address is the fake's: nothing to reach (test_hostile checks the reachability)
    monkeypatch.setattr("study.launchers.check_ray_address", lambda field, address: None)
    for settings, up, want in (
            ({"name": "ray", "num_cpus": 3}, False,
             [("init", {"num_cpus": 3, "include_dashboard": False, "log_to_driver": False,
                        "configure_logging": False}), ("shutdown", {})]),
            ({"name": "ray", "address": "auto"}, False,
             [("init", {"address": "auto", "log_to_driver": False,
                        "configure_logging": False}), ("shutdown", {})]),
            ({"name": "ray"}, True, [])):
        running, calls[:] = [up], []
        with RayEngine(LauncherSettings.from_dict(settings)):
            pass
        assert calls == want, settings


def test_a_worker_leaves_when_its_parent_is_gone():
    """The watchdog each local worker starts: it calls ``leave`` once the parent id is not
    the one it was given (here one that is not ours from the start)."""
    import os
    import threading

    from study.launchers import watch_parent

    left = threading.Event()
    watch_parent(os.getppid() + 10_000_000, poll_s=0.01, leave=left.set)
    assert left.wait(5.0)
    stays = threading.Event()
    watch_parent(os.getppid(), poll_s=0.01, leave=stays.set)
    assert not stays.wait(0.2)  # its parent is alive: it keeps running


@pytest.mark.slow  # two interpreters import navfail's stack: about 9 s
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_killed_parent_leaves_no_local_worker_behind(tmp_path):
    """A parent that dies mid-task (as under a kill) takes its pool's workers with it."""
    import os
    import subprocess
    import time

    script = tmp_path / "parent.py"
    script.write_text(
        "import os, time\n"
        "from study.launchers import LocalEngine, LauncherSettings\n"
        "class Sleeps:\n"
        "    name, key = 'sleeps', 'sleeps'\n"
        "    def __call__(self):\n"
        "        time.sleep(60)\n"
        "        return self.name\n"
        "if __name__ == '__main__':\n"
        "    eng = LocalEngine(LauncherSettings.from_dict({'workers': 1}))\n"
        "    eng.__enter__()\n"
        "    eng._pool.submit(os.getpid).result()\n"  # the worker is up: say its pid
        "    print(eng._pool.submit(os.getpid).result(), flush=True)\n"
        "    eng._pool.submit(Sleeps())\n"
        "    time.sleep(1.0)\n"
        "    os._exit(0)\n")
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    worker = int(out.stdout.split()[-1])

    def running() -> bool:  # a zombie waiting for init to reap it has stopped
        try:
            with open(f"/proc/{worker}/stat") as f:
                return f.read().rsplit(")", 1)[1].split()[0] != "Z"
        except FileNotFoundError:
            return False

    deadline = time.monotonic() + 10.0
    while running() and time.monotonic() < deadline:
        time.sleep(0.05)
    if running():
        os.kill(worker, 9)
        raise AssertionError(f"worker {worker} outlived its parent by 10 s")
