"""Validation of settings and inputs: one error type, one set of checks.

Every error navfail raises on purpose about a setting, a file or an argument is a
:class:`ConfigError` whose message starts with the field's name and says what is
allowed. It subclasses ``ValueError``, so callers that catch ``ValueError`` keep
working; the scripts (:func:`navfail.cli.run_validated`) print it as one line
and exit 2, while any other exception is a bug and keeps its traceback.

>>> check_int("n_episodes", 5, low=1)
5
>>> check_int("n_episodes", "few", low=1)
Traceback (most recent call last):
...
navfail.checks.ConfigError: n_episodes: must be an integer >= 1, got 'few'
>>> check_choice("policy", "hover", ("scale", "stop_rotate"))
Traceback (most recent call last):
...
navfail.checks.ConfigError: policy: unknown 'hover'; allowed: scale, stop_rotate
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np


class ConfigError(ValueError):
    """A setting, file or argument navfail cannot use; the message names the field."""


class Interrupted(RuntimeError):
    """A run stopped by a signal (SIGTERM from a scheduler); the message says how to
    resume. Scripts exit with ``exit_code`` (128 + the signal number), never 0."""

    def __init__(self, message: str, exit_code: int = 143,
                 checkpoint: str | None = None) -> None:
        super().__init__(message)
        self.exit_code = exit_code
        self.checkpoint = checkpoint


def _is_int(v: Any) -> bool:
    return not isinstance(v, bool) and isinstance(v, int | np.integer)


def check_int(name: str, v: Any, low: int | None = None, high: int | None = None) -> int:
    """``v`` as an int within ``[low, high]``, or a :class:`ConfigError` naming ``name``."""
    if not _is_int(v) or (low is not None and v < low) or (high is not None and v > high):
        rng = (f" in [{low}, {high}]" if low is not None and high is not None
               else f" >= {low}" if low is not None else f" <= {high}" if high is not None
               else "")
        raise ConfigError(f"{name}: must be an integer{rng}, got {v!r}")
    return int(v)


def check_number(name: str, v: Any, low: float = -math.inf, high: float = math.inf, *,
                 open_low: bool = False, open_high: bool = False) -> float:
    """``v`` as a finite float within the bounds (closed unless ``open_*``)."""
    ok = (not isinstance(v, bool) and isinstance(v, int | float | np.integer | np.floating)
          and math.isfinite(float(v)))
    if ok:
        x = float(v)
        ok = (x > low if open_low else x >= low) and (x < high if open_high else x <= high)
    if not ok:
        if math.isfinite(low) and math.isfinite(high):
            lo, hi = ("(" if open_low else "["), (")" if open_high else "]")
            rng = f" in {lo}{low:g}, {high:g}{hi}"
        elif math.isfinite(low):
            rng = f" {'>' if open_low else '>='} {low:g}"
        elif math.isfinite(high):
            rng = f" {'<' if open_high else '<='} {high:g}"
        else:
            rng = ""
        raise ConfigError(f"{name}: must be a finite number{rng}, got {v!r}")
    return float(v)


def check_bool(name: str, v: Any, *, allow_none: bool = False) -> bool | None:
    """``v`` if it is true or false (or None, when ``allow_none``).

    >>> check_bool("data.verify", "yes")
    Traceback (most recent call last):
    ...
    navfail.checks.ConfigError: data.verify: must be true or false, got 'yes'
    """
    if v is None and allow_none:
        return None
    if not isinstance(v, bool | np.bool_):
        raise ConfigError(f"{name}: must be true or false{', or null' if allow_none else ''}, "
                          f"got {v!r}")
    return bool(v)


def check_choice(name: str, v: Any, allowed: Iterable[str]) -> str:
    """``v`` if it is one of ``allowed``."""
    allowed = list(allowed)
    if v not in allowed:
        raise ConfigError(f"{name}: unknown {v!r}; allowed: {', '.join(map(str, allowed))}")
    return v


def reject_unknown(name: str, given: Mapping[str, Any], allowed: Iterable[str]) -> None:
    """Refuse keys of ``given`` that are not in ``allowed``, naming the first."""
    allowed = list(allowed)
    unknown = sorted(set(given) - set(allowed))
    if unknown:
        where = f"{name}." if name else ""
        raise ConfigError(f"{where}{unknown[0]}: unknown setting; allowed: "
                          f"{', '.join(sorted(allowed)) or 'none'}")
