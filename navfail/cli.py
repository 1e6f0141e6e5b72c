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

from navfail.checks import ConfigError, Interrupted
from navfail.files import atomic_write

__all__ = ["atomic_write", "copy_file", "run_validated", "set_project_root", "write_csv",
           "write_json", "write_text"]


def set_project_root(script: str) -> Path:
    """Point ``NAVFAIL_ROOT`` (used by ``configs/paths``) at the repository root."""
    root = Path(script).resolve().parents[1]
    os.environ.setdefault("NAVFAIL_ROOT", str(root))
    return root


def run_validated(fn: Callable[[], Any]) -> Any:
    """Run ``fn``; a :class:`~navfail.checks.ConfigError` (a setting, file or argument
    navfail refused, naming it) or a refused overwrite exits 2 with its one-line message;
    an :class:`~navfail.checks.Interrupted` run exits 143 saying how to resume. Anything
    else is a bug and keeps its traceback."""
    try:
        return fn()
    except (ConfigError, FileExistsError) as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)
    except Interrupted as e:
        print(f"interrupted: {e}", file=sys.stderr)
        sys.exit(e.exit_code)


def jsonable(o: Any) -> Any:
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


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
    return write_text(path, json.dumps(obj, indent=2, default=jsonable) + "\n")
