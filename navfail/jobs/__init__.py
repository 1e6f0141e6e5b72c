"""The Hydra jobs behind ``scripts/*.py``: one module per job, one decorator for all.

Each job is a function of its composed config, made an entry point by
:func:`hydra_job`: Hydra reads ``configs/<name>.yaml`` of the checkout (the
``NAVFAIL_ROOT`` the script sets), and a bad setting is one line and exit status 2
(:func:`navfail.cli.run_validated`). Called with a config (``main(cfg)``), the job
runs on it directly, as a Hydra main does; a job that reads Hydra's runtime settings
(``HydraConfig``: train, reproduce) needs them set, as Hydra sets them. Nothing below
``navfail.jobs`` imports it.
"""

from __future__ import annotations

import contextlib
import functools
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

Job = Callable[[DictConfig], Any]


def hydra_job(config_name: str, config_dir: Callable[[], Path] | None = None
              ) -> Callable[[Job], Callable[..., Any]]:
    """Make ``fn(cfg)`` the Hydra entry point of ``<config_dir>/<config_name>.yaml``
    (``config_dir``: a function giving the folder; the checkout's ``configs/`` without)."""
    def wrap(fn: Job) -> Callable[..., Any]:
        from navfail.cli import configs_dir, run_validated

        @functools.wraps(fn)
        def task(cfg: DictConfig) -> Any:
            with console_to_log():
                return run_validated(lambda: fn(cfg))

        @functools.wraps(fn)
        def main(cfg: DictConfig | None = None) -> Any:
            if cfg is not None:
                return task(cfg)
            import hydra

            from navfail.cli import unknown_override

            folder = (config_dir or configs_dir)()
            name = chosen_config_name(sys.argv[1:], config_name)
            if (why := unknown_override(folder, name, sys.argv[1:])) is not None:
                print(f"error: {why}", file=sys.stderr)
                sys.exit(2)
            return hydra.main(version_base="1.3", config_path=str(folder),
                              config_name=config_name)(task)()

        return main

    return wrap


def chosen_config_name(argv: list[str], default: str) -> str:
    """The primary config a command line chose (``--config-name NAME``, ``-cn NAME`` or
    ``--config-name=NAME``), else ``default``.

    >>> chosen_config_name(["--config-name", "closed_loop_families", "x=1"], "closed_loop")
    'closed_loop_families'
    """
    for i, a in enumerate(argv):
        if a.startswith("--config-name="):
            return a.split("=", 1)[1]
        if a in ("--config-name", "-cn") and i + 1 < len(argv):
            return argv[i + 1]
    return default


class _Tee:
    """A stream that writes to the console and to the run's log file."""

    def __init__(self, console: Any, log: Any) -> None:
        self.console, self.log = console, log

    def write(self, text: str) -> int:
        self.log.write(text)
        return self.console.write(text)

    def flush(self) -> None:
        self.log.flush()
        self.console.flush()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.console, name)


@contextlib.contextmanager
def console_to_log() -> Iterator[None]:
    """What the job prints, on stdout and stderr, also goes to ``<run folder>/<job>.log``,
    the file Hydra's logging writes (one record of the run beside its outputs). Outside a
    Hydra run (a job called with a config) nothing is copied."""
    from hydra.core.hydra_config import HydraConfig

    try:
        hc = HydraConfig.get()
        path = Path(hc.runtime.output_dir) / f"{hc.job.name}.log"
    except ValueError:  # no Hydra run
        yield
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a", buffering=1) as log:
        out, err = sys.stdout, sys.stderr
        sys.stdout, sys.stderr = _Tee(out, log), _Tee(err, log)
        try:
            yield
        finally:
            sys.stdout, sys.stderr = out, err
