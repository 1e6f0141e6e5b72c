"""Reading a Lightning checkpoint with torch alone (no Lightning import): what export
and resume need, loaded with ``weights_only=True`` (a checkpoint is data, never code)."""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any

import torch

from navfail.checks import ConfigError


def read_checkpoint(path: str | Path, field: str = "ckpt") -> dict[str, Any]:
    """Load a checkpoint with ``weights_only=True``; errors name ``field`` and the file."""
    p = Path(path)
    if p.is_dir():
        raise ConfigError(f"{field}: {path} is a folder; give the checkpoint file (e.g. "
                          "<run>/fold_0/best.ckpt)")
    if not p.is_file():
        raise ConfigError(f"{field}: no such file {path}")
    try:
        ck = torch.load(p, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError:
        raise ConfigError(f"{field}: {path} holds more than tensors and plain data (or is no "
                          "checkpoint at all); navfail loads checkpoints as data only, never "
                          "as code, so only checkpoints it wrote load") from None
    except Exception as e:
        why = str(e).strip().splitlines()[0] if str(e).strip() else ""
        raise ConfigError(f"{field}: {path} is not a readable checkpoint (truncated, empty or "
                          f"another format: {type(e).__name__}{': ' + why[:200] if why else ''})"
                          ) from None
    if not isinstance(ck, dict):
        raise ConfigError(f"{field}: {path} is not a checkpoint (it holds a "
                          f"{type(ck).__name__}, not the mapping Lightning writes)")
    return ck
