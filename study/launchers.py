"""Fan the reproduction out on an existing engine: local worker processes, Ray or submitit.

A task is one cross-validation (a :class:`~navfail.training.spec.RunSpec` on the
table a data config builds, :class:`CVTask`) or one analysis that reads no
cross-validation (the closed loop, :class:`AnalysisTask`). A task is a pure function
of what it carries: the worker rebuilds the table from the data config (simulated
episodes come from the shared disk cache), runs, and writes its result into the run
store through the store's atomic writer, so a killed worker leaves no partial file
and a re-run computes only what is missing. The parent reads the results back from
the store as if it had computed them.

Every task runs with :attr:`LauncherSettings.threads_per_task` threads whatever the
engine and the number of workers, so the stored results are the same bytes under
every launcher (the 1D-conv's are not the same bytes at 1 and at 2 threads, the other
models' are). Engines:

- ``local`` (default): a pool of worker processes on this machine, one per core unless
  ``workers`` says; ``workers=1`` runs every task here, in this process, in turn.
- ``ray``: Ray core tasks; ``ray.init()`` starts a local cluster, ``address=`` joins a
  running one (``address=auto`` the one this machine belongs to). The store and cache
  folders must be reachable from every node (a shared file system).
- ``submitit``: submitit's SLURM executor (``cluster=slurm``), or its local executor
  (``cluster=local``), the tested stand-in.

>>> LauncherSettings.from_dict({"name": "local", "workers": 2}).workers
2
>>> LauncherSettings.from_dict({"name": "dask"})
Traceback (most recent call last):
...
navfail.checks.ConfigError: launcher.name: unknown 'dask'; allowed: local, ray, submitit
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import queue
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from logging.handlers import QueueHandler
from pathlib import Path
from typing import Any

from navfail.checks import ConfigError, bounds, from_mapping
from navfail.cli import check_ray_address
from navfail.training.spec import RunSpec

log = logging.getLogger(__name__)

ENGINES = ("local", "ray", "submitit")


@dataclass(frozen=True)
class LauncherSettings:
    """The ``launcher`` block of ``configs/reproduce.yaml`` (``configs/launcher/*.yaml``)."""

    name: str = field(default="local", metadata=bounds(choices=ENGINES))
    #: local worker processes; 0: one per core (1: every task in this process)
    workers: int = field(default=0, metadata=bounds(0))
    #: threads of each task (torch, OpenMP, numba, joblib), the same under every engine
    threads_per_task: int = field(default=1, metadata=bounds(1))
    #: Ray: the cluster to join ("auto", "ray://host:10001"); empty: start a local one
    address: str = ""
    #: Ray: CPUs of the local cluster it starts (0: every core)
    num_cpus: int = field(default=0, metadata=bounds(0))
    #: submitit: slurm, or local (its stand-in on one machine)
    cluster: str = field(default="slurm", metadata=bounds(choices=("slurm", "local")))
    #: submitit: where its job scripts and logs go
    folder: str = "logs/submitit"
    timeout_min: int = field(default=120, metadata=bounds(1))
    mem_gb: int = field(default=4, metadata=bounds(1))
    #: submitit on SLURM: the partition (empty: the cluster's default)
    slurm_partition: str = ""

    @classmethod
    def from_dict(cls, d: Any) -> LauncherSettings:
        s = from_mapping(cls, d, "launcher")
        if s.name == "ray":  # an address nothing answers at: named now, not after 30 s
            check_ray_address("launcher.address", s.address)
        return s

    @property
    def parallel(self) -> bool:
        """Whether tasks run beside each other (not all in this process, in turn)."""
        return self.name != "local" or self.n_workers() > 1

    def n_workers(self) -> int:
        """Local worker processes: ``workers``, or as many as the cores hold tasks."""
        if self.workers:
            return self.workers
        return max(1, cpu_count() // self.threads_per_task)


def cpu_count() -> int:
    """The cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (
        os.cpu_count() or 1)


# numba's own is set by call: numba re-reads its variable at each compilation and refuses
# a change once its threads run
_THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                     "LOKY_MAX_CPU_COUNT")


@contextlib.contextmanager
def task_threads(n: int) -> Iterator[None]:
    """Run the body with ``n`` threads in every library a task uses: torch, numba, the
    OpenMP and BLAS pools (XGBoost, NumPy) and joblib's count of cores (the random
    forest's ``n_jobs=-1``); restored afterwards."""
    import numba
    import torch
    from threadpoolctl import threadpool_limits

    before = (torch.get_num_threads(), numba.get_num_threads(),
              {v: os.environ.get(v) for v in _THREAD_VARIABLES})
    for v in _THREAD_VARIABLES:
        os.environ[v] = str(n)
    torch.set_num_threads(n)
    numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))
    try:
        with threadpool_limits(n):
            yield
    finally:
        torch.set_num_threads(before[0])
        numba.set_num_threads(before[1])
        for v, old in before[2].items():
            if old is None:
                os.environ.pop(v, None)
            else:
                os.environ[v] = old


@dataclass(frozen=True)
class CVTask:
    """One cross-validation: ``spec`` on the table of the data config ``data`` (JSON)."""

    spec: RunSpec
    data: str
    seed: int
    cache_dir: str | None
    store: str

    @property
    def name(self) -> str:
        s = self.spec
        params = ",".join(f"{k}={v:g}" for k, v in s.params)
        return (f"{s.data}/{s.model}/{s.scheme}" + (f"[{params}]" if params else "")
                + (f" {s.protocol}" if s.protocol != "group_kfold" else "")
                + (f" cal {s.cal_fraction:g}" if s.cal_fraction else "")
                + (f" costs {':'.join(f'{c:g}' for c in s.cost_ratio)}"
                   if s.cost_ratio else ""))

    @property
    def key(self) -> str:
        """The task's identity: the store, the spec and the data config."""
        return f"{self.store}/{self.spec.key(self.data)}"

    def __call__(self) -> str:
        from navfail.training.runs import cv_predictions

        cv_predictions(self.spec, _table(self.data, self.seed, self.cache_dir),
                       store=self.store)
        return self.name


@dataclass(frozen=True)
class AnalysisTask:
    """One analysis that reads no cross-validation, computed and stored by a worker:
    ``compute(analysis, cfg, store, fig_dir, path)`` (the runner's own function, given
    by reference, e.g. :func:`study.reproduce.compute_analysis`)."""

    analysis: str
    cfg: str  # the resolved reproduction config, JSON
    store: str
    fig_dir: str
    path: str
    compute: Callable[[str, dict, Path, Path, Path], Any]

    @property
    def name(self) -> str:
        return f"analysis {self.analysis}"

    @property
    def key(self) -> str:
        return self.path

    def __call__(self) -> str:
        self.compute(self.analysis, json.loads(self.cfg), Path(self.store),
                     Path(self.fig_dir), Path(self.path))
        return self.name


Task = CVTask | AnalysisTask

#: Tables a worker keeps, the most recently used last: tasks of one data config follow
#: each other, but the analyses interleave a few (a table is tens of MB)
_TABLES: dict[tuple[str, int], Any] = {}
KEEP_TABLES = 4


def _table(data: str, seed: int, cache_dir: str | None) -> Any:
    """The table of a data config, built once per worker process (up to
    :data:`KEEP_TABLES` kept)."""
    from navfail.data.load import load_table

    key = (data, seed)
    table = _TABLES.pop(key, None)
    if table is None:
        table = load_table(json.loads(data), seed, cache_dir)
        while len(_TABLES) >= KEEP_TABLES:
            _TABLES.pop(next(iter(_TABLES)))
    _TABLES[key] = table
    return table


def _run_task(task: Task, threads: int, log_level: int | None = None
              ) -> tuple[str, float, list[logging.LogRecord]]:
    """Run ``task`` with ``threads`` threads: its name, its seconds and, in a worker
    (``log_level`` given: the parent's level for navfail's loggers), the records navfail's
    loggers emitted at that level or above, for the parent to hand to its own handlers
    (the run's log file, the console) as if it had computed the task itself."""
    t0 = time.perf_counter()
    with task_threads(threads), _kept_records(log_level) as records:
        name = task()
    return name, time.perf_counter() - t0, records


def _to_log_files(record: logging.LogRecord) -> None:
    """Hand a worker's record to this process's file handlers (the run's log) only: the
    console shows one line per task, in the order the tasks are collected, not every
    fold line of every worker with its own time stamp."""
    logger: logging.Logger | None = logging.getLogger(record.name)
    while logger is not None:
        for h in logger.handlers:
            if isinstance(h, logging.FileHandler) and record.levelno >= h.level:
                h.handle(record)
        logger = logger.parent if logger.propagate else None


@contextlib.contextmanager
def _kept_records(level: int | None) -> Iterator[list[logging.LogRecord]]:
    """The records of navfail's loggers at ``level`` or above while the body runs, made
    picklable by ``logging.handlers.QueueHandler`` (the message, with any traceback,
    formatted into text); none kept for ``None``: the task runs in the parent, whose
    handlers see them already."""
    records: list[logging.LogRecord] = []
    if level is None:
        yield records
        return
    kept: queue.SimpleQueue = queue.SimpleQueue()
    keep, logger = QueueHandler(kept), logging.getLogger("navfail")
    keep.setLevel(level)
    before = logger.level
    logger.addHandler(keep)
    logger.setLevel(level)
    try:
        yield records
    finally:
        logger.removeHandler(keep)
        logger.setLevel(before)
        while not kept.empty():
            records.append(kept.get())


def watch_parent(parent: int, poll_s: float = 1.0,
                 leave: Callable[[], None] = lambda: os._exit(1)) -> None:
    """In a worker: a daemon thread that calls ``leave`` (exit at once) when the process
    that started it is gone (its parent id is no longer ``parent``), so a reproduction
    killed mid-run leaves no worker computing tasks nobody will read."""
    import threading

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(poll_s)
        leave()

    threading.Thread(target=watch, name="navfail-watch-parent", daemon=True).start()


class Engine:
    """Tasks handed to an engine as they are found (:meth:`submit`), waited for by name
    (:meth:`wait`); use as a context manager. The base runs each task here, at once."""

    def __init__(self, settings: LauncherSettings, report: Callable[[str], None] = print
                 ) -> None:
        self.settings = settings
        self.report = report
        self._jobs: dict[str, Any] = {}
        self._names: dict[str, str] = {}
        self._collected: dict[str, str | None] = {}  # key -> None (done) or why it failed
        self._t0 = time.perf_counter()
        #: the level a worker keeps navfail's log records at, to hand them back here
        self.log_level = logging.getLogger("navfail").getEffectiveLevel()

    def __enter__(self) -> Engine:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def describe(self) -> str:
        return "in this process, in turn"

    def submit(self, task: Task) -> str:
        """Hand ``task`` to the engine (once: a task already handed is not run again)."""
        if task.key not in self._jobs:
            if not self._jobs:
                self.report(f"[reproduce] tasks on {self.settings.name} ({self.describe()}, "
                            f"{self.settings.threads_per_task} thread(s) each)")
            self._names[task.key] = task.name
            self._jobs[task.key] = self._start(task)
        return task.key

    def wait(self, keys: Sequence[str]) -> list[str]:
        """Wait for the tasks ``keys``; what made any of them fail, named."""
        failed = []
        for k in keys:
            if k not in self._collected:
                try:
                    name, sec, records = self._result(self._jobs[k])
                    for record in records:  # a worker's log, into the run's log file
                        _to_log_files(record)
                    self._collected[k] = None
                    self.report(f"[reproduce]   {len(self._collected)}/{len(self._jobs)} "
                                f"{name}: {sec:.1f} s")
                except Exception as e:  # named; the other tasks run on
                    self._collected[k] = f"{self._names[k]}: {type(e).__name__}: {e}"
            if self._collected[k] is not None:
                failed.append(self._collected[k])
        return failed

    def _start(self, task: Task) -> Any:
        try:
            return _run_task(task, self.settings.threads_per_task)
        except Exception as e:
            return e

    def _result(self, job: Any) -> tuple[str, float, list[logging.LogRecord]]:
        if isinstance(job, Exception):
            raise job
        return job

    def close(self) -> None:
        if not self._jobs:
            return
        failed = self.wait(list(self._jobs))
        self.report(f"[reproduce] {len(self._jobs)} tasks done in "
                    f"{time.perf_counter() - self._t0:.1f} s"
                    + (f", {len(failed)} failed" if failed else ""))


class LocalEngine(Engine):
    """A pool of worker processes on this machine."""

    def __enter__(self) -> LocalEngine:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        # spawn, not fork: the parent holds torch's and OpenMP's thread pools, which a
        # forked child inherits broken
        self._pool = ProcessPoolExecutor(self.settings.n_workers(),
                                         mp_context=multiprocessing.get_context("spawn"),
                                         initializer=watch_parent, initargs=(os.getpid(),))
        return super().__enter__()  # type: ignore[return-value]

    def describe(self) -> str:
        return f"{self.settings.n_workers()} worker processes"

    def _start(self, task: Task) -> Any:
        return self._pool.submit(_run_task, task, self.settings.threads_per_task,
                                 self.log_level)

    def _result(self, job: Any) -> tuple[str, float, list[logging.LogRecord]]:
        return job.result()

    def close(self) -> None:
        try:
            super().close()
        finally:
            self._pool.shutdown(cancel_futures=True)


class RayEngine(Engine):
    """Ray core tasks, on a local cluster started here or on one joined by address."""

    def __enter__(self) -> RayEngine:
        try:
            import ray
        except ImportError:
            raise ConfigError("launcher=ray: Ray is not installed; pip install "
                              "'navfail[cluster]'") from None
        self._ray = ray
        self._started = not ray.is_initialized()
        if self._started:
            s = self.settings
            kw: dict[str, Any] = {"address": s.address} if s.address else {
                "num_cpus": s.num_cpus or cpu_count(), "include_dashboard": False}
            ray.init(**kw, log_to_driver=False, configure_logging=False)
        self._remote = ray.remote(num_cpus=self.settings.threads_per_task,
                                  max_retries=1)(_run_task)
        return super().__enter__()  # type: ignore[return-value]

    def describe(self) -> str:
        a = self.settings.address
        return f"cluster {a}" if a else "a local Ray cluster"

    def _start(self, task: Task) -> Any:
        return self._remote.remote(task, self.settings.threads_per_task, self.log_level)

    def _result(self, job: Any) -> tuple[str, float, list[logging.LogRecord]]:
        return self._ray.get(job)

    def close(self) -> None:
        try:
            super().close()
        finally:
            if self._started:
                self._ray.shutdown()


class SubmititEngine(Engine):
    """submitit jobs: on SLURM, or on submitit's local executor."""

    def __enter__(self) -> SubmititEngine:
        import submitit

        s = self.settings
        self._ex = submitit.AutoExecutor(folder=s.folder, cluster=s.cluster)
        params: dict[str, Any] = {"timeout_min": s.timeout_min,
                                  "cpus_per_task": s.threads_per_task, "mem_gb": s.mem_gb,
                                  "name": "navfail-reproduce"}
        if s.cluster == "slurm" and s.slurm_partition:
            params["slurm_partition"] = s.slurm_partition
        self._ex.update_parameters(**params)
        return super().__enter__()  # type: ignore[return-value]

    def describe(self) -> str:
        return f"submitit {self.settings.cluster}"

    def _start(self, task: Task) -> Any:
        return self._ex.submit(_run_task, task, self.settings.threads_per_task,
                               self.log_level)

    def _result(self, job: Any) -> tuple[str, float, list[logging.LogRecord]]:
        return job.result()


def engine(settings: LauncherSettings, report: Callable[[str], None] = print) -> Engine:
    """The engine ``settings`` names (enter it to start it)."""
    if settings.name == "ray":
        return RayEngine(settings, report)
    if settings.name == "submitit":
        return SubmititEngine(settings, report)
    return LocalEngine(settings, report) if settings.n_workers() > 1 else Engine(
        settings, report)


def run_tasks(tasks: Sequence[Task], settings: LauncherSettings,
              report: Callable[[str], None] = print) -> None:
    """Run ``tasks`` on the engine ``settings`` names; a task that fails is named and
    raises once every other task has finished (what finished is stored)."""
    with engine(settings, report) as e:
        keys = [e.submit(t) for t in tasks]
        failed = e.wait(keys)
    if failed:
        raise RuntimeError(f"{len(failed)} of {len(tasks)} tasks failed (the rest are "
                           f"stored; a re-run computes only these): " + "; ".join(failed))
