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
>>> check_list("policies", "scale")
Traceback (most recent call last):
...
navfail.checks.ConfigError: policies: must be a list, e.g. policies=[scale] or [a,b], got 'scale'
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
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


def check_threshold(v: Any, name: str = "threshold") -> float:
    """A decision threshold (or a list entry of them): a number in [0, 1].

    >>> check_threshold(1.5, "thresholds")
    Traceback (most recent call last):
    ...
    navfail.checks.ConfigError: thresholds: must be a finite number in [0, 1], got 1.5
    """
    return check_number(name, v, 0.0, 1.0)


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


def check_list(name: str, v: Any, *, min_len: int = 0) -> list:
    """``v`` as a list (a YAML / Hydra list, list or tuple), never a string read letter
    by letter; at least ``min_len`` entries.

    >>> check_list("debounce", [[1, 1]])
    [[1, 1]]
    >>> check_list("weightings", [], min_len=1)
    Traceback (most recent call last):
    ...
    navfail.checks.ConfigError: weightings: must list at least 1 entry, got []
    """
    from collections.abc import Sequence

    if isinstance(v, str | bytes | Mapping) or not isinstance(v, Sequence):
        shown = str(v) if isinstance(v, str) else "a"
        raise ConfigError(f"{name}: must be a list, e.g. {name.rsplit('.', 1)[-1]}=[{shown}] "
                          f"or [a,b], got {brief(v)}")
    out = list(v)
    if len(out) < min_len:
        raise ConfigError(f"{name}: must list at least {min_len} "
                          f"entr{'y' if min_len == 1 else 'ies'}, got {out!r}")
    return out


#: Longest error message a person is shown (characters); longer ones are cut in the middle.
MAX_MESSAGE = 1000


def brief(v: Any, limit: int = 200) -> str:
    """``repr(v)`` cut to about ``limit`` characters; a long list or tuple shows its first
    and last items and how many lie between.

    >>> brief([f"r{i}" for i in range(5, 100_000)])
    "['r5', 'r6', 'r7', ... 99,989 more ..., 'r99997', 'r99998', 'r99999'] (99,995 items)"
    >>> brief("x" * 500, limit=20)
    "'xxxxxxxxx ... (502 characters)"
    """
    if isinstance(v, list | tuple) and len(v) > 6:
        head = ", ".join(brief(x, limit // 7) for x in v[:3])
        tail = ", ".join(brief(x, limit // 7) for x in v[-3:])
        o, c = ("[", "]") if isinstance(v, list) else ("(", ")")
        return f"{o}{head}, ... {len(v) - 6:,} more ..., {tail}{c} ({len(v):,} items)"
    r = repr(v)
    return r if len(r) <= limit else f"{r[:limit // 2]} ... ({len(r):,} characters)"


def bounded(message: str, limit: int = MAX_MESSAGE) -> str:
    """``message`` as one readable line: at most ``limit`` characters, the middle cut.

    >>> bounded("a" * 100 + "z" * 100, limit=80)
    'aaaaaaaaaaaaaaaaaaaaaaaaaa ... (160 characters cut) ... zzzzzzzzzzzzzz'
    """
    if len(message) <= limit:
        return message
    keep = max(limit - 40, 20)
    head = keep * 2 // 3
    tail = keep - head
    cut = len(message) - head - tail
    return f"{message[:head]} ... ({cut:,} characters cut) ... {message[-tail:]}"


def check_choice(name: str, v: Any, allowed: Iterable[str]) -> str:
    """``v`` if it is one of ``allowed``."""
    allowed = list(allowed)
    if v not in allowed:
        raise ConfigError(f"{name}: unknown {v!r}; allowed: {', '.join(map(str, allowed))}")
    return v


def check_path(name: str, v: Any) -> Path:
    """``v`` as a path: a non-empty string (or path), never a number or a list.

    >>> check_path("log", 123)
    Traceback (most recent call last):
    ...
    navfail.checks.ConfigError: log: must be a file or folder path, got 123
    """
    if isinstance(v, os.PathLike) or (isinstance(v, str) and v.strip()):
        return Path(v)
    raise ConfigError(f"{name}: must be a file or folder path, got {brief(v)}")


def _nearest_existing(p: Path) -> Path:
    """``p``, or the nearest folder above it that exists (the root at worst)."""
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def check_output_path(name: str, path: Any) -> Path:
    """``path`` as a place a file can be written, checked before any work: every folder
    above it that exists is a folder (not a file in the way) and the nearest one is
    writable (the missing ones are made when writing).

    >>> import tempfile
    >>> a_file = tempfile.NamedTemporaryFile()
    >>> try:
    ...     check_output_path("out", f"{a_file.name}/robot.parquet")
    ... except ConfigError as e:
    ...     print(str(e).replace(a_file.name, "<a file>"))
    out: cannot write <a file>/robot.parquet: <a file> is a file, not a folder
    """
    p = check_path(name, path)
    if p.is_dir():
        raise ConfigError(f"{name}: {p} is a folder; give a file name")
    parent = _nearest_existing(p.parent)
    if not parent.is_dir():
        raise ConfigError(f"{name}: cannot write {p}: {parent} is a file, not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ConfigError(f"{name}: cannot write {p}: the folder {parent} is not writable")
    return p


def check_output_dir(name: str, path: Any) -> Path:
    """``path`` as a folder that can be made or written, checked before any work: it is
    no file, every folder above it that exists is a folder, and the nearest existing one
    is writable.

    >>> import tempfile
    >>> a_file = tempfile.NamedTemporaryFile()
    >>> try:
    ...     check_output_dir("hydra.run.dir", f"{a_file.name}/out")
    ... except ConfigError as e:
    ...     print(str(e).replace(a_file.name, "<a file>"))
    hydra.run.dir: cannot make the folder <a file>/out: <a file> is a file, not a folder
    """
    p = check_path(name, path)
    if p.exists() and not p.is_dir():
        raise ConfigError(f"{name}: {p} is a file; give a folder")
    parent = _nearest_existing(p)
    if not parent.is_dir():
        raise ConfigError(f"{name}: cannot make the folder {p}: {parent} is a file, not a "
                          "folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ConfigError(f"{name}: cannot write in {p}: the folder {parent} is not writable")
    return p


def reject_unknown(name: str, given: Mapping[str, Any], allowed: Iterable[str]) -> None:
    """Refuse keys of ``given`` that are not in ``allowed``, naming the first."""
    allowed = list(allowed)
    unknown = sorted(set(given) - set(allowed))
    if unknown:
        where = f"{name}." if name else ""
        raise ConfigError(f"{where}{unknown[0]}: unknown setting; allowed: "
                          f"{', '.join(sorted(allowed)) or 'none'}")


# ---------------------------------------------------------------- declarative settings


@dataclasses.dataclass(frozen=True)
class Bounds:
    """What a setting allows, written once beside its field (:func:`bounds`)."""

    low: float | None = None
    high: float | None = None
    open_low: bool = False
    open_high: bool = False
    choices: tuple[str, ...] | None = None
    optional: bool = False  # None is allowed (e.g. "keep all")
    min_len: int = 0  # a tuple's least number of entries
    max_len: int | None = None  # and its most


def bounds(low: float | None = None, high: float | None = None, *, open_low: bool = False,
           open_high: bool = False, choices: Iterable[str] | None = None,
           optional: bool = False, min_len: int = 0) -> dict[str, Bounds]:
    """Field metadata for :func:`from_mapping` and :func:`check_fields`, in the spirit of
    scikit-learn's ``_parameter_constraints``: the rule lives on the field.

    >>> @dataclasses.dataclass(frozen=True)
    ... class Tick:
    ...     dt: float = dataclasses.field(default=0.1, metadata=bounds(0.0, open_low=True))
    ...     mode: str = dataclasses.field(default="a", metadata=bounds(choices=("a", "b")))
    >>> from_mapping(Tick, {"dt": 0.05}, "bag")
    Tick(dt=0.05, mode='a')
    >>> from_mapping(Tick, {"dt": 0}, "bag")
    Traceback (most recent call last):
    ...
    navfail.checks.ConfigError: bag.dt: must be a finite number > 0, got 0
    >>> from_mapping(Tick, {"mode": "c"}, "bag")
    Traceback (most recent call last):
    ...
    navfail.checks.ConfigError: bag.mode: unknown 'c'; allowed: a, b
    """
    return {"bounds": Bounds(low, high, open_low, open_high,
                             None if choices is None else tuple(choices), optional, min_len)}


def _default_of(f: dataclasses.Field) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return None


def check_value(name: str, v: Any, ref: Any, b: Bounds | None = None) -> Any:
    """``v`` checked and converted as a setting whose default is ``ref`` (its type: bool,
    int, float, str, or a tuple of numbers) under the rule ``b``."""
    b = b or Bounds()
    if v is None and b.optional:
        return None
    lo = -math.inf if b.low is None else b.low
    hi = math.inf if b.high is None else b.high
    if isinstance(ref, bool):
        return check_bool(name, v)
    if isinstance(ref, int):
        int_lo = (None if b.low is None else
                  math.floor(b.low) + 1 if b.open_low else math.ceil(b.low))
        int_hi = (None if b.high is None else
                  math.ceil(b.high) - 1 if b.open_high else math.floor(b.high))
        return check_int(name, v, low=int_lo, high=int_hi)
    if isinstance(ref, float):
        return check_number(name, v, lo, hi, open_low=b.open_low, open_high=b.open_high)
    if isinstance(ref, tuple):  # entries alike: choices, integers, pairs or numbers
        items = check_list(name, v, min_len=b.min_len)
        if b.max_len is not None and len(items) > b.max_len:
            raise ConfigError(f"{name}: at most {b.max_len} entries, got {brief(items)}")
        first = ref[0] if ref else None
        if b.choices is not None:
            return tuple(check_choice(name, x, b.choices) for x in items)
        if isinstance(first, str):  # names checked where they are known
            for x in items:
                if not isinstance(x, str):
                    raise ConfigError(f"{name}: entries must be names (strings), got "
                                      f"{brief(x)}")
            return tuple(items)
        if isinstance(first, tuple):
            return tuple(check_value(name, x, first, Bounds(b.low, b.high, b.open_low,
                                                            b.open_high, min_len=len(first),
                                                            max_len=len(first)))
                         for x in items)
        if _is_int(first):
            return tuple(check_value(name, x, 0, Bounds(b.low, b.high, b.open_low,
                                                        b.open_high)) for x in items)
        return tuple(check_number(name, x, lo, hi, open_low=b.open_low,
                                  open_high=b.open_high) for x in items)
    if b.choices is not None:
        return check_choice(name, v, b.choices)
    if isinstance(ref, str) and not isinstance(v, str):
        raise ConfigError(f"{name}: must be a string, got {brief(v)}")
    return v


def from_mapping(cls: type, d: Any, prefix: str, extra: Iterable[str] = ()) -> Any:
    """The dataclass ``cls`` from a config mapping: an unknown key is refused (keys in
    ``extra`` belong to someone else and are skipped), each given value is checked by
    its field's type and :func:`bounds`, and the others keep their defaults."""
    if d is None:
        d = {}
    if not isinstance(d, Mapping):
        raise ConfigError(f"{prefix}: must be a mapping, got {brief(d)}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    skip = set(extra)
    reject_unknown(prefix, {k: v for k, v in d.items() if k not in skip}, fields)
    at = f"{prefix}." if prefix else ""
    kw = {k: check_value(f"{at}{k}", v, _default_of(fields[k]),
                         fields[k].metadata.get("bounds"))
          for k, v in d.items() if k in fields}
    return cls(**kw)


def check_fields(obj: Any, prefix: str) -> None:
    """Every field of the dataclass instance ``obj`` against its :func:`bounds` (for an
    instance built in code rather than from a mapping)."""
    at = f"{prefix}." if prefix else ""
    for f in dataclasses.fields(obj):
        b = f.metadata.get("bounds")
        if b is not None:
            check_value(f"{at}{f.name}", getattr(obj, f.name), _default_of(f), b)
