"""The ``hydra/launcher=ray`` config node."""

from dataclasses import dataclass, field
from typing import Any

from hydra.core.config_store import ConfigStore


@dataclass
class RayLauncherConf:
    _target_: str = "hydra_plugins.navfail_ray_launcher.ray_launcher.RayLauncher"
    # ray.init(**init) (address, num_cpus, ...), ray.remote(**remote) (num_cpus, num_gpus)
    ray: dict[str, Any] = field(default_factory=lambda: {
        "init": {"address": None, "num_cpus": None, "include_dashboard": False},
        "remote": {"num_cpus": 1, "max_retries": 0}})


ConfigStore.instance().store(group="hydra/launcher", name="ray", node=RayLauncherConf,
                             provider="navfail")
