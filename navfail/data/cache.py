"""Atomic, verified ``.npz`` caches for simulated datasets.

A cache file holds the arrays plus a JSON manifest with the SHA-256 of every
array's bytes. Writing goes to a temporary file in the same folder, then
``os.replace`` (atomic on POSIX and Windows), so a crash never leaves a
half-written cache under the real name. Reading recomputes the hashes; a
truncated, corrupt or mismatching file raises :class:`CacheError`, and
:func:`load_or_build` reports it, deletes it and rebuilds.
"""

from __future__ import annotations

import hashlib
import json
import logging
import warnings
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from navfail.files import atomic_write

log = logging.getLogger(__name__)

_MANIFEST = "__manifest__"


class CacheError(RuntimeError):
    """A cache file exists but cannot be trusted (truncated, corrupt, or mismatched)."""


def _digest(a: np.ndarray) -> str:
    h = hashlib.sha256()
    h.update(str(a.dtype).encode())
    h.update(str(a.shape).encode())
    h.update(np.ascontiguousarray(a).view(np.uint8).reshape(-1).data)
    return h.hexdigest()


def save(path: str | Path, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> Path:
    """Write ``arrays`` and ``meta`` to ``path`` atomically."""
    path = Path(path)
    manifest = {"meta": meta, "sha256": {k: _digest(v) for k, v in arrays.items()}}
    blob = np.frombuffer(json.dumps(manifest, sort_keys=True).encode(), dtype=np.uint8)

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as f:
            np.savez(f, **arrays, **{_MANIFEST: blob})

    atomic_write(path, write)
    return path


def load(path: str | Path, expect_meta: dict[str, Any] | None = None
         ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Read and verify a cache file; raise :class:`CacheError` if it cannot be trusted."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            names = set(z.files)
            if _MANIFEST not in names:
                raise CacheError(f"{path}: no manifest (not a navfail cache)")
            manifest = json.loads(bytes(z[_MANIFEST]).decode())
            expected = manifest["sha256"]
            if set(expected) != names - {_MANIFEST}:
                raise CacheError(f"{path}: arrays {sorted(names - {_MANIFEST})} do not match "
                                 f"the manifest {sorted(expected)}")
            arrays = {k: z[k] for k in expected}
            meta = manifest["meta"]
    except CacheError:
        raise
    except (OSError, ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile,
            json.JSONDecodeError, UnicodeDecodeError) as e:
        raise CacheError(f"{path}: unreadable cache ({type(e).__name__}: {e})") from e
    for k, a in arrays.items():
        if _digest(a) != expected[k]:
            raise CacheError(f"{path}: array {k!r} fails its sha256 check")
    if not isinstance(meta, dict):
        raise CacheError(f"{path}: manifest meta is not a mapping")
    if expect_meta is not None:
        for k, v in expect_meta.items():
            if meta.get(k) != v:
                raise CacheError(f"{path}: meta {k}={meta.get(k)!r}, expected {v!r}")
    return arrays, meta


def load_or_build(path: str | Path, build: Callable[[], tuple[dict[str, np.ndarray],
                                                              dict[str, Any]]],
                  expect_meta: dict[str, Any] | None = None
                  ) -> tuple[dict[str, np.ndarray], dict[str, Any], bool]:
    """Load ``path`` if it is a valid cache, else build, save and return it.

    Returns ``(arrays, meta, from_cache)``. A corrupt file is reported with a
    warning, removed and rebuilt; it is never used. A cache that cannot be written
    (a read-only or full disk, a file where the folder should be) is reported with a
    warning and the built data is returned anyway: caching is an optimisation, never
    a reason to lose the work.
    """
    path = Path(path)
    if path.exists():
        try:
            arrays, meta = load(path, expect_meta)
            return arrays, meta, True
        except CacheError as e:
            log.warning("discarding corrupt cache, rebuilding: %s", e)
            try:
                path.unlink(missing_ok=True)
            except OSError as err:
                log.warning("cannot remove the corrupt cache %s (%s); it stays unused", path,
                            err)
    arrays, meta = build()
    try:
        save(path, arrays, meta)
    except OSError as e:
        log.warning("cannot write the cache %s (%s); continuing without caching", path, e)
        warnings.warn(f"cache not written: {path} ({e}); continuing without caching",
                      RuntimeWarning, stacklevel=2)
    return arrays, meta, False
