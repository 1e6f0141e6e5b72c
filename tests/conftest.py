from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def script_env(tmp_path: Path) -> dict[str, str]:
    """Environment for running a script in a subprocess with its own cache and log folders."""
    env = dict(os.environ)
    env["NAVFAIL_CACHE_DIR"] = str(tmp_path / "cache")
    env["NAVFAIL_ROOT"] = str(ROOT)
    return env


@pytest.fixture
def python() -> str:
    return sys.executable


def train_in_process(overrides: list[str], out: Path) -> dict:
    """``scripts/train.py <overrides>`` in this process (Hydra compose, the run folder set by
    hand), for tests that check what training produces rather than the script around it."""
    from hydra import compose, initialize_config_dir
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import open_dict

    from navfail.experiments.train import train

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
