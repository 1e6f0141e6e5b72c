"""Small helpers shared by the Hydra entry points in ``scripts/``."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from navfail.checks import ConfigError, Interrupted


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
