"""Small helpers shared by the Hydra entry points in ``scripts/``."""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np


def set_project_root(script: str) -> Path:
    """Point ``NAVFAIL_ROOT`` (used by ``configs/paths``) at the repository root."""
    root = Path(script).resolve().parents[1]
    os.environ.setdefault("NAVFAIL_ROOT", str(root))
    return root


def run_validated(fn: Callable[[], Any]) -> Any:
    """Run ``fn``; a ``ValueError`` from config validation exits 2 with its message."""
    try:
        return fn()
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)


def _jsonable(o: Any) -> Any:
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def write_json(path: str | Path, obj: Any) -> Path:
    """Write ``obj`` as indented JSON atomically (temporary file, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(obj, indent=2, default=_jsonable) + "\n")
    os.replace(tmp, path)
    return path
