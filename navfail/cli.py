"""Small helpers shared by the Hydra entry points in ``scripts/``."""

from __future__ import annotations

import csv
import json
import os
import shutil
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


def atomic_write(path: str | Path, write: Callable[[Path], Any]) -> Path:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then rename it over
    ``path``: a crash never leaves a half-written file under the real name."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` atomically."""
    return atomic_write(path, lambda tmp: tmp.write_text(text))


def copy_file(src: str | Path, dst: str | Path) -> Path:
    """Copy ``src`` to ``dst`` atomically."""
    return atomic_write(dst, lambda tmp: shutil.copyfile(src, tmp))


def write_csv(path: str | Path, rows: list[dict], fieldnames: list[str] | tuple[str, ...]
              ) -> Path:
    """Write ``rows`` as CSV with a header atomically (fields not named are left out)."""
    def write(tmp: Path) -> None:
        with open(tmp, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(fieldnames), extrasaction="ignore")
            w.writeheader()
            w.writerows(rows)

    return atomic_write(path, write)


def write_json(path: str | Path, obj: Any) -> Path:
    """Write ``obj`` as indented JSON atomically (temporary file, then rename)."""
    return write_text(path, json.dumps(obj, indent=2, default=_jsonable) + "\n")
