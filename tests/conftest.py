from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: The jobs whose configs are the study's (``study/configs/``); the others' are ``configs/``.
STUDY_JOBS = ("reproduce", "closed_loop")


# the study is not installed: a second interpreter a test starts finds it in the checkout,
# as `python -m study.reproduce` from the checkout does
os.environ["PYTHONPATH"] = os.pathsep.join(
    p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)


def config_dir(job: str) -> Path:
    """The folder of ``job``'s primary config (the study's configs find the product's
    groups through ``NAVFAIL_ROOT``, set here as the scripts set it)."""
    os.environ.setdefault("NAVFAIL_ROOT", str(ROOT))
    return ROOT / "study" / "configs" if job in STUDY_JOBS else ROOT / "configs"

#: numba's thread count for the scripts the tests start in a second interpreter.
CHILD_THREADS: dict[str, str] = {}


def _share_the_cores() -> None:
    """Under pytest-xdist (``make test``: one process per core), each test process and the
    scripts it starts use their share of the cores. Without this every process runs one
    torch and one numba thread per core, and on 2 cores the busy-waiting threads of two
    processes cost more CPU time than the second process saves. A plain ``pytest`` run
    keeps the libraries' defaults. Only the thread counts change: the simulator's output
    does not depend on them (``tests/sim/test_determinism.py``, which still compares one
    thread against ``numba.config.NUMBA_NUM_THREADS``)."""
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "0"))
    if workers < 1:
        return
    import numba
    import torch

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    n = max(1, (cores or 1) // workers)
    torch.set_num_threads(n)
    numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))
    # every child inherits these; numba re-reads NUMBA_NUM_THREADS from the environment
    # when it compiles and refuses a change once its threads run, so that one goes only to
    # the children started with child_env
    os.environ["OMP_NUM_THREADS"] = os.environ["MKL_NUM_THREADS"] = str(n)
    CHILD_THREADS["NUMBA_NUM_THREADS"] = str(n)
    # the reproduction's tasks run in the test's own process (launcher.workers), unless a
    # test asks for workers: the test processes already hold every core
    os.environ["NAVFAIL_WORKERS"] = "1"


_share_the_cores()


def child_env(**extra: str) -> dict[str, str]:
    """The environment for a script started in a second interpreter: this one's, with the
    thread share of :func:`_share_the_cores`, plus ``extra``."""
    return {**os.environ, **CHILD_THREADS, **extra}


@pytest.fixture
def script_env(tmp_path: Path) -> dict[str, str]:
    """Environment for running a script in a subprocess with its own cache and log folders."""
    return child_env(NAVFAIL_CACHE_DIR=str(tmp_path / "cache"), NAVFAIL_ROOT=str(ROOT))


@pytest.fixture
def python() -> str:
    return sys.executable


def train_in_process(overrides: list[str], out: Path) -> dict:
    """``scripts/train.py <overrides>`` in this process (Hydra compose, the run folder set by
    hand), for tests that check what training produces rather than the script around it."""
    from hydra import compose, initialize_config_dir
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import open_dict

    from navfail.jobs.train import run as train

    os.environ.setdefault("NAVFAIL_ROOT", str(ROOT))
    if not any(o.startswith("paths.checkpoint_dir=") for o in overrides):
        # checkpoints beside the run, not in the repository's checkpoints/
        overrides = [*overrides, f"paths.checkpoint_dir={out / 'checkpoints'}"]
    with initialize_config_dir(str(ROOT / "configs"), version_base="1.3"):
        cfg = compose("train", overrides=overrides, return_hydra_config=True)
    with open_dict(cfg):
        cfg.hydra.runtime.output_dir = str(out)
    out.mkdir(parents=True, exist_ok=True)
    HydraConfig.instance().set_config(cfg)
    try:
        return train(cfg)
    finally:
        HydraConfig.instance().cfg = None


def script_in_process(name: str, args: list[str], capsys, monkeypatch,
                      env: dict[str, str] | None = None) -> tuple[int, str, str]:
    """``python scripts/<name>.py <args>`` in this process: ``(exit code, stdout,
    stderr)``. For tests of a script's argument handling and exit codes, without a
    second interpreter start (a few seconds of imports each); Hydra's global state is
    cleared afterwards."""
    for k, v in (env or {}).items():
        if k not in CHILD_THREADS:  # this process's numba threads already run
            monkeypatch.setenv(k, v)
    script = str(ROOT / "scripts" / f"{name}.py")
    monkeypatch.setattr(sys, "argv", [script, *args])
    code = _run_main(script)
    out = capsys.readouterr()
    return code, out.out, out.err


def run_script(name: str, args: list[str], env: dict[str, str] | None = None
               ) -> tuple[int, str, str]:
    """:func:`script_in_process` without pytest's function fixtures (for fixtures of wider
    scope): environment and ``sys.argv`` patched for the call, output captured."""
    import contextlib
    import io


    script = str(ROOT / "scripts" / f"{name}.py")
    out, err = io.StringIO(), io.StringIO()
    with pytest.MonkeyPatch.context() as mp, contextlib.redirect_stdout(out), \
            contextlib.redirect_stderr(err):
        for k, v in (env or {}).items():
            mp.setenv(k, v)
        mp.setattr(sys, "argv", [script, *args])
        code = _run_main(script)
    return code, out.getvalue(), err.getvalue()


def _run_main(script: str) -> int:
    """Run ``script`` as ``__main__`` here; its exit code (Hydra's global state cleared)."""
    import runpy

    from hydra.core.global_hydra import GlobalHydra

    try:
        runpy.run_path(script, run_name="__main__")
    except SystemExit as e:
        return e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
    finally:
        GlobalHydra.instance().clear()
    return 0


@pytest.fixture(scope="module")
def sim():
    """40 simulated episodes of the primary configuration: ``(config, episodes)``."""
    from navfail.sim import SimConfig, simulate

    cfg = SimConfig.from_dict({"n_episodes": 40})
    return cfg, simulate(cfg, 0)


@pytest.fixture(scope="module")
def exported(sim, tmp_path_factory):
    """The episodes of :func:`sim` as a Parquet episode log."""
    from navfail.data import logs, sim_recordings

    cfg, ep = sim
    path = tmp_path_factory.mktemp("log") / "sim.parquet"
    logs.write_log(path, sim_recordings.log_from_episodes(ep, cfg))
    return path


@pytest.fixture(scope="session")
def quick(tmp_path_factory):
    """The quick-profile reproduction, computed once per test run and shared by the tests
    that read it, in every test process: the first process to ask computes it, in its own
    process, while the others wait on a file lock (``filelock``) and then read it. Its run
    folder, its store (``cache``) and its standard output. Tests that change the store
    work on a copy."""
    from filelock import FileLock

    base = tmp_path_factory.getbasetemp()
    shared = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    tmp = shared / "quick"
    with FileLock(str(shared / "quick.lock")):
        done, failed = tmp / "stdout.txt", shared / "quick.failed"
        if failed.exists():  # another process computed it and failed: say so, once
            pytest.fail(f"the quick reproduction failed in another test process:\n"
                        f"{failed.read_text()[-3000:]}")
        if not done.exists():
            code, out, err = run_script(
                "reproduce", ["profile=quick", f"hydra.run.dir={tmp / 'a'}"],
                {"NAVFAIL_CACHE_DIR": str(tmp / "cache"), "NAVFAIL_ROOT": str(ROOT)})
            if code != 0:
                failed.write_text(err)
            assert code == 0, err[-3000:]
            done.write_text(out)
    return {"out": tmp / "a", "cache": tmp / "cache", "stdout": done.read_text()}


#: The test files that take longest (measured), run first: under pytest-xdist's
#: ``loadfile`` a long file collected last starts when the other process is nearly done,
#: and the suite waits for it alone. ``study/tests/test_engines.py`` reads the quick
#: reproduction that ``study/tests/test_reproduce.py`` computes first: it follows it.
LONGEST_FIRST = ("study/tests/test_reproduce.py", "tests/test_logs.py",
                 "study/tests/test_engines.py", "tests/test_hostile.py",
                 "tests/test_train.py", "tests/test_monitor.py")


def pytest_collection_modifyitems(items: list) -> None:
    def rank(item) -> int:
        path = item.nodeid.split("::", 1)[0]
        return LONGEST_FIRST.index(path) if path in LONGEST_FIRST else len(LONGEST_FIRST)

    items.sort(key=rank)  # stable: each file keeps its own order
