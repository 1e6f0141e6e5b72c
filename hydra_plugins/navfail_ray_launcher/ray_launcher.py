"""Each job of a Hydra sweep as one Ray core task."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hydra.core.hydra_config import HydraConfig
from hydra.core.singleton import Singleton
from hydra.core.utils import JobReturn, configure_log, filter_overrides, run_job, setup_globals
from hydra.plugins.launcher import Launcher
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig, OmegaConf, open_dict

log = logging.getLogger(__name__)


def _execute_job(idx: int, overrides: Sequence[str], hydra_context: HydraContext,
                 config: DictConfig, task_function: TaskFunction,
                 singleton_state: dict[Any, Any]) -> JobReturn:
    """One sweep job, in a Ray worker (as Hydra's joblib launcher runs one)."""
    setup_globals()
    Singleton.set_state(singleton_state)
    sweep_config = hydra_context.config_loader.load_sweep_config(config, list(overrides))
    with open_dict(sweep_config):
        sweep_config.hydra.job.id = f"{sweep_config.hydra.job.name}_{idx}"
        sweep_config.hydra.job.num = idx
    HydraConfig.instance().set_config(sweep_config)
    return run_job(hydra_context=hydra_context, config=sweep_config,
                   task_function=task_function, job_dir_key="hydra.sweep.dir",
                   job_subdir_key="hydra.sweep.subdir")


class RayLauncher(Launcher):
    def __init__(self, ray: dict[str, Any] | None = None) -> None:
        self.ray_cfg = OmegaConf.to_container(ray, resolve=True) if OmegaConf.is_config(
            ray) else dict(ray or {})
        self.config: DictConfig | None = None
        self.task_function: TaskFunction | None = None
        self.hydra_context: HydraContext | None = None

    def setup(self, *, hydra_context: HydraContext, task_function: TaskFunction,
              config: DictConfig) -> None:
        self.config, self.task_function, self.hydra_context = (config, task_function,
                                                               hydra_context)

    def launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int
               ) -> Sequence[JobReturn]:
        import ray

        setup_globals()
        assert self.config is not None and self.task_function is not None
        assert self.hydra_context is not None
        configure_log(self.config.hydra.hydra_logging, self.config.hydra.verbose)
        sweep_dir = Path(str(self.config.hydra.sweep.dir))
        sweep_dir.mkdir(parents=True, exist_ok=True)
        init = {k: v for k, v in (self.ray_cfg.get("init") or {}).items() if v is not None}
        remote = {k: v for k, v in (self.ray_cfg.get("remote") or {}).items() if v is not None}
        started = not ray.is_initialized()
        if started:
            ray.init(**init, log_to_driver=False, configure_logging=False)
        log.info("Ray is launching %d jobs, sweep output dir: %s", len(job_overrides), sweep_dir)
        for idx, overrides in enumerate(job_overrides):
            log.info("\t#%d : %s", idx, " ".join(filter_overrides(overrides)))
        try:
            job = ray.remote(**remote)(_execute_job)
            state = Singleton.get_state()
            refs = [job.remote(initial_job_idx + idx, overrides, self.hydra_context,
                               self.config, self.task_function, state)
                    for idx, overrides in enumerate(job_overrides)]
            return ray.get(refs)
        finally:
            if started:
                ray.shutdown()
