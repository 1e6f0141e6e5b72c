"""What every benchmark shares: the checkout root, best-of-n timing and the model configs."""

from __future__ import annotations

import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def best_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def model_estimator(name: str, **over):
    """The estimator factory of ``configs/model/<name>.yaml`` with overrides."""
    from hydra import compose, initialize_config_dir

    from navfail.models.factory import estimator_factory

    with initialize_config_dir(str(ROOT / "configs" / "model"), version_base="1.3"):
        return estimator_factory({**dict(compose(name)), **over})


def run_spec(name: str, table, scheme: str, **over):
    """The :class:`~navfail.training.spec.RunSpec` of ``configs/model/<name>.yaml``
    (with overrides) under ``scheme`` on ``table``."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from navfail.training.spec import RunSpec

    with initialize_config_dir(str(ROOT / "configs" / "model"), version_base="1.3"):
        cfg = {**OmegaConf.to_container(compose(name), resolve=True), **over}
    return RunSpec.build(data="sim", table=table, model=name, model_cfg=cfg, scheme=scheme)
