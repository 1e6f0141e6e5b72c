"""Reading a Lightning checkpoint with torch alone (no Lightning import): what export
and resume need, loaded with ``weights_only=True`` (a checkpoint is data, never code)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from navfail.checks import ConfigError


def read_checkpoint(path: str | Path, field: str = "ckpt") -> dict[str, Any]:
    """Load a checkpoint with ``weights_only=True``; errors name ``field`` and the file."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{field}: no such file {path}")
    try:
        return torch.load(p, map_location="cpu", weights_only=True)
    except Exception as e:
        raise ConfigError(f"{field}: {path} is not a readable checkpoint ({e})") from e
