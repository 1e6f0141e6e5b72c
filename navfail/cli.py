"""Small helpers shared by the Hydra entry points in ``scripts/``."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from navfail.checks import (
    ConfigError,
    Interrupted,
    bounded,
    check_choice,
    check_int,
    check_number,
    check_output_dir,
    reject_unknown,
)


def set_project_root(script: str) -> Path:
    """Point ``NAVFAIL_ROOT`` (used by ``configs/paths``) at the repository root."""
    root = Path(script).resolve().parents[1]
    os.environ.setdefault("NAVFAIL_ROOT", str(root))
    return root


def configs_dir() -> Path:
    """The checkout's ``configs/``: under ``NAVFAIL_ROOT``, else beside the package."""
    root = os.environ.get("NAVFAIL_ROOT") or Path(__file__).resolve().parents[1]
    return Path(root).resolve() / "configs"


def data_config(name: str, configs: str | Path | None = None) -> dict[str, Any]:
    """``configs/data/<name>.yaml`` composed as Hydra composes it for a job (its label
    rule and window settings come from the ``labels`` and ``windows`` groups), as a dict.
    """
    from hydra import compose, initialize_config_dir

    root = configs_dir() if configs is None else Path(configs).resolve()
    with initialize_config_dir(str(root), version_base="1.3"):
        cfg = compose(f"data/{name}")
    return OmegaConf.to_container(cfg["data"], resolve=True)


def run_validated(fn: Callable[[], Any]) -> Any:
    """Run ``fn``; a :class:`~navfail.checks.ConfigError` (a setting, file or argument
    navfail refused, naming it) or a refused overwrite exits 2 with its one-line message;
    a file that cannot be read or written (a full disk, a read-only folder, a file in the
    way) exits 1 with the operating system's reason and the path; an
    :class:`~navfail.checks.Interrupted` run exits 143 saying how to resume. Every message
    is bounded to :data:`navfail.checks.MAX_MESSAGE` characters. Anything else is a bug
    and keeps its traceback."""
    try:
        return fn()
    except (ConfigError, FileExistsError) as e:
        print(f"error: {bounded(str(e))}", file=sys.stderr)
        sys.exit(2)
    except OSError as e:
        print(f"error: {bounded(describe_os_error(e))}", file=sys.stderr)
        sys.exit(1)
    except Interrupted as e:
        print(f"interrupted: {bounded(str(e))}", file=sys.stderr)
        sys.exit(e.exit_code)


def describe_os_error(e: OSError) -> str:
    """One line for a failed read or write: the path and the operating system's reason.

    >>> describe_os_error(OSError(28, "No space left on device", "/mnt/x/alerts.csv"))
    '/mnt/x/alerts.csv: No space left on device'
    """
    if e.filename is not None and e.strerror:
        return f"{e.filename}: {e.strerror}"
    return str(e) or type(e).__name__


def _check_optional(name: str, v: Any, low: int) -> None:
    if v is not None:
        check_int(name, v, low=low)


def check_launcher(launcher: Any) -> None:
    """Refuse a setting of a launcher navfail documents (joblib, submitit local and
    SLURM, Ray) that the plugin would only reject with a traceback mid-sweep, naming it.

    >>> try:
    ...     check_launcher({"_target_": "hydra_plugins.hydra_joblib_launcher."
    ...                     "joblib_launcher.JoblibLauncher", "n_jobs": 0})
    ... except ConfigError as e:
    ...     print(e)
    hydra.launcher.n_jobs: must be a non-zero integer (-1: every core, k > 0: k jobs), got 0
    """
    c = OmegaConf.to_container(launcher, resolve=True) if isinstance(launcher, DictConfig) \
        else dict(launcher or {})
    target = str(c.get("_target_", ""))
    at = "hydra.launcher."
    if target.endswith("JoblibLauncher"):
        n = c.get("n_jobs", -1)
        if isinstance(n, bool) or not isinstance(n, int) or n == 0:
            raise ConfigError(f"{at}n_jobs: must be a non-zero integer (-1: every core, k > 0: "
                              f"k jobs), got {n!r}")
        if c.get("backend") is not None:
            check_choice(f"{at}backend", c["backend"],
                         ("loky", "threading", "multiprocessing", "sequential"))
        if c.get("prefer") is not None:
            check_choice(f"{at}prefer", c["prefer"], ("processes", "threads"))
        if c.get("require") is not None:
            check_choice(f"{at}require", c["require"], ("sharedmem",))
        check_int(f"{at}verbose", c.get("verbose", 0), low=0)
        if c.get("timeout") is not None:
            check_number(f"{at}timeout", c["timeout"], 0.0, open_low=True)
        b = c.get("batch_size", "auto")
        if b != "auto" and not (str(b).isdigit() and int(b) >= 1):
            raise ConfigError(f"{at}batch_size: must be 'auto' or an integer >= 1, got {b!r}")
        if c.get("mmap_mode") is not None:
            check_choice(f"{at}mmap_mode", c["mmap_mode"], ("r+", "r", "w+", "c"))
    elif "submitit_launcher" in target:
        check_int(f"{at}timeout_min", c.get("timeout_min", 60), low=1)
        check_int(f"{at}tasks_per_node", c.get("tasks_per_node", 1), low=1)
        check_int(f"{at}nodes", c.get("nodes", 1), low=1)
        for name, low in (("cpus_per_task", 1), ("gpus_per_node", 0), ("mem_gb", 1),
                          ("cpus_per_gpu", 1), ("gpus_per_task", 0)):
            _check_optional(f"{at}{name}", c.get(name), low)
        for name, low in (("array_parallelism", 1), ("max_num_timeout", 0),
                          ("signal_delay_s", 0)):
            if name in c:
                check_int(f"{at}{name}", c[name], low=low)
    elif "ray_launcher" in target:
        ray = c.get("ray") or {}
        init, remote = ray.get("init") or {}, ray.get("remote") or {}
        _check_optional(f"{at}ray.init.num_cpus", init.get("num_cpus"), 1)
        _check_optional(f"{at}ray.init.num_gpus", init.get("num_gpus"), 0)
        if remote.get("num_cpus") is not None:
            check_number(f"{at}ray.remote.num_cpus", remote["num_cpus"], 0.0, open_low=True)
        if remote.get("num_gpus") is not None:
            check_number(f"{at}ray.remote.num_gpus", remote["num_gpus"], 0.0)
        check_ray_address(f"{at}ray.init.address", init.get("address"))


def check_ray_address(field: str, address: Any, timeout_s: float = 3.0) -> None:
    """Refuse, in seconds and naming ``field``, a Ray address nothing answers at: ``auto``
    with no cluster on this machine, or a ``host:port`` (``ray://host:port``) that does
    not accept a connection (Ray itself retries for about 30 s, then names neither).
    Empty or None: a local cluster is started, nothing to check."""
    if address in (None, ""):
        return
    if not isinstance(address, str):
        raise ConfigError(f"{field}: must be 'auto', host:port or ray://host:port, got "
                          f"{address!r}")
    if address == "auto":
        try:
            from ray._private.services import canonicalize_bootstrap_address_or_die
        except ImportError:  # another Ray: its own message, later
            return
        try:
            canonicalize_bootstrap_address_or_die("auto")
        except ConnectionError:
            raise ConfigError(f"{field}: 'auto' finds no running Ray cluster on this machine "
                              "(start one with `ray start --head`, give its address, or "
                              "leave the address empty for a local cluster)") from None
        return
    import socket

    hostport = address.removeprefix("ray://")
    host, _, port = hostport.rpartition(":")
    if not host or not port.isdigit():
        raise ConfigError(f"{field}: {address!r} is not 'auto', host:port or "
                          "ray://host:port")
    try:
        socket.create_connection((host, int(port)), timeout=timeout_s).close()
    except OSError as e:
        raise ConfigError(f"{field}: nothing answers at {address} ({e.strerror or e}); "
                          "is the Ray cluster running there?") from None


def unknown_override(config_dir: Path, config_name: str, argv: list[str]) -> str | None:
    """The first ``key=value`` override whose top-level key the job's config does not
    have, with the settings it may have meant (``n_episodes=300`` for train: did you mean
    ``data.n_episodes``?), as one line; None when every key is known. Hydra's own message
    names neither the job's settings nor a near one."""
    import difflib

    import yaml

    primary = yaml.safe_load((config_dir / f"{config_name}.yaml").read_text()) or {}
    known = set(primary) - {"defaults"}
    for d in primary.get("defaults") or []:
        if isinstance(d, dict):
            for k in d:
                known.add(k.removeprefix("override ").lstrip("/").split("@")[-1]
                          .split("/")[0].split(".")[0])
        elif isinstance(d, str):
            known.add(d.split("@")[-1].split("/")[0])
    bad = None
    for a in argv:
        if a.startswith(("-", "+", "~")) or "=" not in a:
            continue
        key = a.split("=", 1)[0]
        if "/" in key or key.startswith("hydra.") or key.split(".")[0] in known:
            continue
        bad = key
        break
    if bad is None:
        return None
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(str(config_dir), version_base="1.3"):
        cfg = OmegaConf.to_container(compose(config_name), resolve=False)

    def paths(d: Any, pre: str = "") -> list[str]:
        out = []
        for k, v in (d.items() if isinstance(d, dict) else ()):
            out.append(pre + str(k))
            out += paths(v, f"{pre}{k}.")
        return out

    every = paths(cfg)
    leaf = bad.split(".")[-1]
    near = [p for p in every if p.endswith("." + bad) or p.split(".")[-1] == leaf]
    near += difflib.get_close_matches(bad, [p for p in every if p not in near], n=2)
    hint = f"; did you mean {' or '.join(near[:3])}?" if near else ""
    return f"{bad}: unknown setting of {config_name}{hint}"


def job_config_groups() -> str:
    """The config groups this job chooses from, one ``group: option, ...`` line each: the
    groups of its own defaults list (``hydra.runtime.choices``), not every group under the
    config folder (``train.py --help`` would list ``bag``, which only import and replay
    read). Hydra's help template calls it as ``${navfail_groups:}``."""
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.hydra_config import HydraConfig

    choices = HydraConfig.get().runtime.choices
    loader = GlobalHydra.instance().config_loader()
    groups = sorted(g for g in choices if "/" not in g and "@" not in g and g != "hydra")
    # a group of another root on the search path lists only its chosen option
    return "\n".join(f"{g}: {', '.join(sorted(loader.get_group_options(g)) or [choices[g]])}"
                     for g in groups)


if not OmegaConf.has_resolver("navfail_groups"):
    OmegaConf.register_new_resolver("navfail_groups", lambda: job_config_groups())


def check_new_top_level_keys(overrides: list[str], config: DictConfig) -> None:
    """Refuse ``+name=value`` that adds a top-level setting the job does not have: the job
    would never read it (a typo of a real setting, usually). Nested additions
    (``+trainer.x``, ``+model.x``, ``+weighting_params.fixed.lam``) are each block's to
    check.

    >>> check_new_top_level_keys(["+foo=1"], OmegaConf.create({"seed": 0, "foo": 1}))
    Traceback (most recent call last):
    ...
    navfail.checks.ConfigError: foo: unknown setting; allowed: seed
    """
    for o in overrides:
        if not o.startswith("+") or o.startswith("++"):
            continue
        key = o[1:].split("=", 1)[0]
        if "." not in key and "/" not in key:
            reject_unknown("", {key: None}, (k for k in config if k not in ("hydra", key)))


class SettingsCheck(Callback):
    """Hydra callback (``configs/hydra/default.yaml``): before a run, refuses a new
    top-level setting (:func:`check_new_top_level_keys`); before a sweep, also checks the
    launcher's settings (:func:`check_launcher`); either exits 2 with one line."""

    def on_run_start(self, config: DictConfig, **kwargs: Any) -> None:
        self._check(config, launcher=False)

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        self._check(config, launcher=True)

    @staticmethod
    def _check(config: DictConfig, launcher: bool) -> None:
        try:
            # the run's folder first: Hydra makes it before any navfail code runs
            key = "sweep" if launcher else "run"
            check_output_dir(f"hydra.{key}.dir", str(config.hydra[key].dir))
            check_new_top_level_keys(list(config.hydra.overrides.task), config)
            if launcher:
                check_launcher(config.hydra.launcher)
        except ConfigError as e:
            print(f"error: {bounded(str(e))}", file=sys.stderr)
            sys.exit(2)


#: The columns of a sweep's table: what each run was, then its mean metrics.
SWEEP_METRICS = ("hsr", "cdr", "cw_f1", "fpr", "auroc", "missed_cost")


class SweepSummary(Callback):
    """Hydra callback: a sweep of ``scripts/train.py`` (``-m``) ends with one table over
    its runs, printed and written to the sweep folder as ``sweep_summary.md`` and
    ``.csv`` (each run's mean over its folds, from its ``metrics.json``). Jobs that write
    no ``metrics.json`` add nothing."""

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        import json

        from navfail.files import write_csv, write_text

        sweep = Path(str(config.hydra.sweep.dir))
        rows = []
        def number(p: Path) -> int | None:  # a job folder: <number>[_<model>_<weighting>]
            head = p.name.split("_")[0]
            return int(head) if p.is_dir() and head.isdigit() else None

        jobs = [p for p in sweep.iterdir() if number(p) is not None] if sweep.is_dir() else []
        for job in sorted(jobs, key=number):
            f = job / "metrics.json"
            if not f.is_file():
                continue
            m = json.loads(f.read_text())
            agg = m.get("aggregate") or {}
            rows.append({"job": number(job), "model": m.get("model"),
                         "weighting": (m.get("weighting") or {}).get("scheme"),
                         "data": m.get("data"), "folds": len(m.get("folds") or []),
                         **{k: (agg.get(k) or {}).get("mean") for k in SWEEP_METRICS}})
        if not rows:
            return
        head = ["job", "model", "weighting", "data", "folds", *SWEEP_METRICS]

        def fmt(v: Any) -> str:
            return "-" if v is None else f"{v:.3f}" if isinstance(v, float) else str(v)

        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        lines += ["| " + " | ".join(fmt(r[k]) for k in head) + " |" for r in rows]
        table = "\n".join(lines)
        write_text(sweep / "sweep_summary.md", f"Means over each run's folds.\n\n{table}\n")
        write_csv(sweep / "sweep_summary.csv", rows, head)
        print(f"sweep of {len(rows)} runs (means over folds; {sweep / 'sweep_summary.md'}):")
        print(table)
