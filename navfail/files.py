"""The one atomic file writer every navfail output goes through.

:func:`atomic_write` writes to a uniquely named temporary file beside the target
(so concurrent writers never share one), flushes it to disk, gives it the
permissions a plain ``open`` would, and renames it over the target with
``os.replace`` (atomic on POSIX and Windows): a crash or a kill leaves either
the old file or the new one under the real name, never half of one. A killed
writer can leave its temporary file behind; writers of the same target remove
such leftovers once they are :data:`STALE_AFTER_S` old (a live writer's file is
younger). With ``overwrite=False`` an existing target is refused.

>>> import tempfile, pathlib
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> _ = atomic_write(d / "a.txt", lambda tmp: tmp.write_text("hello"))
>>> (d / "a.txt").read_text()
'hello'
>>> atomic_write(d / "a.txt", lambda tmp: tmp.write_text("again"), overwrite=False)
Traceback (most recent call last):
...
FileExistsError: a.txt: exists; refusing to overwrite it (pass overwrite=true to replace it)
"""

from __future__ import annotations

import csv
import io
import json
import os
import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

#: Age (s) after which a writer's leftover temporary file counts as orphaned.
STALE_AFTER_S = 3600.0


def remove_stale_temps(path: str | Path, older_than_s: float = STALE_AFTER_S) -> int:
    """Delete ``<name>.*.tmp`` leftovers of killed writers of ``path``; returns how many."""
    path = Path(path)
    n, now = 0, time.time()
    if not path.parent.is_dir():
        return 0
    for f in path.parent.glob(f"{path.name}.*.tmp"):
        try:
            if now - f.stat().st_mtime > older_than_s:
                f.unlink()
                n += 1
        except OSError:  # another writer finished or removed it first
            continue
    return n


def atomic_write(path: str | Path, write: Callable[[Path], Any], *,
                 overwrite: bool = True) -> Path:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then rename it over
    ``path``. Errors name the path (a folder that is a file, a read-only folder, a
    full disk); nothing is left under the real name unless the write finished."""
    path = Path(path)
    if not overwrite and path.exists():
        raise FileExistsError(f"{path.name}: exists; refusing to overwrite it (pass "
                              "overwrite=true to replace it)")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError) as e:
        raise OSError(f"{path.parent}: cannot create the folder for {path.name} (a file "
                      f"is in the way: {e})") from e
    remove_stale_temps(path)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; outputs are shared files
        if not overwrite and path.exists():  # appeared while writing
            raise FileExistsError(f"{path.name}: exists; refusing to overwrite it")
        os.replace(tmp, path)
    except FileExistsError:
        Path(tmp).unlink(missing_ok=True)
        raise
    except OSError as e:  # a full disk, a quota, a read-only mount: name the target
        Path(tmp).unlink(missing_ok=True)
        if e.filename is not None and Path(e.filename) != Path(tmp):
            raise  # another file written alongside, already named (a replay's bag)
        reason = e.strerror or str(e) or type(e).__name__
        raise OSError(e.errno, f"cannot write it ({reason}); nothing was written under "
                      "that name", str(path)) from e
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_bytes(path: str | Path, produce: Callable[[io.BytesIO], Any], *,
                       overwrite: bool = True) -> Path:
    """Serialise into memory with ``produce(buffer)``, then write the bytes atomically.

    For writers in C++ (``torch.save``, ``torch.jit.save``, ``torch.export.save``) that
    abort the whole process when the disk fills under them: they never touch the file,
    and a full disk is the ``OSError`` of :func:`atomic_write`.

    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = atomic_write_bytes(d / "b.bin", lambda buf: buf.write(b"abc"))
    >>> (d / "b.bin").read_bytes()
    b'abc'
    """
    buf = io.BytesIO()
    produce(buf)
    data = buf.getvalue()
    return atomic_write(path, lambda tmp: tmp.write_bytes(data), overwrite=overwrite)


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


def strict_json(obj: Any) -> Any:
    """``obj`` with every number that is not finite (NaN, +-inf: a metric undefined on
    a fold) as ``None``, so that the JSON navfail writes is strict JSON, which every
    parser reads (``null``; Python's ``json`` would write bare ``NaN``).

    >>> strict_json({"auroc": float("nan"), "hsr": [0.5, float("inf")]})
    {'auroc': None, 'hsr': [0.5, None]}
    """
    if isinstance(obj, float | np.floating):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: strict_json(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [strict_json(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return strict_json(obj.tolist())
    return obj


def write_json(path: str | Path, obj: Any, strict: bool = True) -> Path:
    """Write ``obj`` as indented JSON atomically (temporary file, then rename): strict
    JSON, a number that is not finite written as ``null`` (:func:`strict_json`), unless
    ``strict=False`` (a store read back only by Python, which keeps NaN as NaN)."""
    if not strict:
        return write_text(path, json.dumps(obj, indent=2, default=jsonable) + "\n")
    return write_text(path, json.dumps(strict_json(obj), indent=2, default=jsonable,
                                       allow_nan=False) + "\n")
