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
