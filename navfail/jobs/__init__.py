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

import functools
from collections.abc import Callable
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
            return run_validated(lambda: fn(cfg))

        @functools.wraps(fn)
        def main(cfg: DictConfig | None = None) -> Any:
            if cfg is not None:
                return task(cfg)
            import hydra

            folder = (config_dir or configs_dir)()
            return hydra.main(version_base="1.3", config_path=str(folder),
                              config_name=config_name)(task)()

        return main

    return wrap
