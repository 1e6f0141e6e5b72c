"""The claims registry: every claim the report judges, its rule and its tolerances, in
one file (``claims.yaml`` beside this module), and the commit where each rule last
changed.

The verdicts (:mod:`study.analyses.verdicts`) read every number of their
rules through :func:`tolerance`, and the report prints each rule (:func:`rule_text`)
with :func:`rule_history`'s commit. Like the verdicts, the registry is left out of the
code digest: changing a rule re-judges the stored results, it recomputes nothing. The
exception is the closed loop, whose verdict is judged inside its analysis and stored
with it: after changing its rule, recompute it (``analysis=closed_loop force=true``).

>>> tolerance("uci", "trivial_tolerance")
0.005
>>> "{" in rule_text("uci")  # the tolerances are filled in
False
"""

from __future__ import annotations

import functools
import itertools
import subprocess
from pathlib import Path
from typing import Any

import yaml

from navfail.checks import ConfigError

PATH = Path(__file__).with_name("claims.yaml")


#: The top-level keys of ``claims.yaml``.
SECTIONS = ("rules", "claims", "rule_changes")
#: What each entry of ``rule_changes`` says.
CHANGE_FIELDS = ("date", "claims", "change", "why")


def _check(data: Any, where: str) -> dict[str, Any]:
    """The registry checked whole when it is loaded, each fault named by its field: the
    sections, every claim's statement, rule and numeric tolerances, every ``{name}`` a
    rule reads being one of its tolerances, and the rule changes' fields."""
    if not isinstance(data, dict) or set(data) != set(SECTIONS):
        raise ConfigError(f"{where}: must hold exactly {', '.join(map(repr, SECTIONS))}, "
                          f"got {sorted(data) if isinstance(data, dict) else type(data).__name__}")
    for section in ("rules", "claims"):
        if not isinstance(data[section], dict):
            raise ConfigError(f"{where}: {section} must be a mapping of names to entries")
    for name, e in data["claims"].items():
        missing = {"claim", "rule", "tolerances"} - set(e or {})
        if missing:
            raise ConfigError(f"{where}: claims.{name} lacks {', '.join(sorted(missing))}")
        bad = [k for k, v in (e["tolerances"] or {}).items()
               if isinstance(v, bool) or not isinstance(v, int | float)]
        if bad:
            raise ConfigError(f"{where}: claims.{name}.tolerances.{bad[0]} must be a number")
    for name, e in data["rules"].items():
        if "rule" not in (e or {}):
            raise ConfigError(f"{where}: rules.{name} lacks rule")
    for section in ("rules", "claims"):
        for name, e in data[section].items():
            tol = e.get("tolerances") or {}
            for part in e["rule"] if isinstance(e["rule"], list) else [e["rule"]]:
                try:
                    str(part).format(**tol)
                except KeyError as k:
                    raise ConfigError(
                        f"{where}: {section}.{name}.rule reads the tolerance {k.args[0]!r}, "
                        f"which {section}.{name}.tolerances does not hold (it holds "
                        f"{', '.join(tol) or 'none'})") from None
                except (IndexError, ValueError) as err:
                    raise ConfigError(f"{where}: {section}.{name}.rule is not a rule text "
                                      f"with {{name}} tolerances: {err}") from None
    changes = data["rule_changes"]
    if not isinstance(changes, list):
        raise ConfigError(f"{where}: rule_changes must be a list")
    for i, c in enumerate(changes):
        if not isinstance(c, dict) or set(c) != set(CHANGE_FIELDS) or not all(
                isinstance(v, str) and v for v in c.values()):
            raise ConfigError(f"{where}: rule_changes[{i}] must say exactly "
                              f"{', '.join(CHANGE_FIELDS)}, each as text")
    return data


@functools.cache
def registry() -> dict[str, Any]:
    """The parsed and checked ``claims.yaml``."""
    return _check(yaml.safe_load(PATH.read_text(encoding="utf-8")), str(PATH))


def rule_changes() -> list[dict[str, str]]:
    """Every change to a verdict rule made after that rule had given a verdict, as
    ``claims.yaml`` lists them (date, claims, change, why)."""
    return list(registry()["rule_changes"])


def entry(name: str) -> dict[str, Any]:
    """A claim's entry (``claim``, ``rule``, ``tolerances``), or a shared rule's."""
    r = registry()
    got = r["claims"].get(name) or r["rules"].get(name)
    if got is None:
        raise ConfigError(f"claims.yaml: no claim or rule {name!r}; known: "
                       f"{', '.join([*r['claims'], *r['rules']])}")
    return got


def tolerance(name: str, key: str) -> float:
    """The tolerance ``key`` of claim ``name``'s rule."""
    tol = entry(name).get("tolerances") or {}
    if key not in tol:
        raise ConfigError(f"claims.yaml: claims.{name}.tolerances has no {key!r}; it has "
                       f"{', '.join(tol) or 'none'}")
    return tol[key]


def rule_parts(name: str) -> list[str]:
    """The rule of ``name`` as its parts (one for most rules), tolerances filled in."""
    e = entry(name)
    parts = e["rule"] if isinstance(e["rule"], list) else [e["rule"]]
    return [p.format(**(e.get("tolerances") or {})) for p in parts]


def rule_text(name: str) -> str:
    """The rule of ``name`` as one paragraph, tolerances filled in."""
    return " ".join(rule_parts(name))


def _git(root: Path, *args: str) -> str:
    return subprocess.run(["git", "-C", str(root), *args], check=True, capture_output=True,
                          text=True).stdout


def _entries(data: dict[str, Any]) -> dict[str, Any]:
    return {**data.get("rules", {}), **data.get("claims", {})}


def rule_history(path: Path = PATH) -> dict[str, dict[str, str]]:
    """For every claim and shared rule of the registry at ``path``: the commit where its
    entry (statement, rule or tolerances) last changed, ``{"commit": <short hash>,
    "date": <YYYY-MM-DD>}``; ``{"commit": "uncommitted"}`` where the working tree's
    entry differs from the last commit's. Empty without the file's full git history (an
    installed package, an untracked copy, a shallow clone), so the report says so
    instead. It follows the registry only: a change to a verdict's logic in
    ``verdicts.py`` is listed under ``rule_changes``."""
    try:
        root = Path(_git(path.parent, "rev-parse", "--show-toplevel").strip())
        rel = path.resolve().relative_to(root.resolve()).as_posix()
        if _git(root, "rev-parse", "--is-shallow-repository").strip() == "true":
            return {}  # the oldest commit there would be the clone's boundary
        # across moves: each commit's version read at the path it had then
        log = [line.split() for line in _git(
            root, "log", "--follow", "--format=@%h %cs", "--name-only", "--", rel
        ).splitlines() if line.strip()]
        commits = [(a[0][1:], a[1], b[0]) for a, b in itertools.pairwise(log)
                   if a[0].startswith("@") and not b[0].startswith("@")]
        versions = [(h, d, _entries(yaml.safe_load(_git(root, "show", f"{h}:{at}")) or {}))
                    for h, d, at in commits]
    except (OSError, subprocess.CalledProcessError, ValueError, yaml.YAMLError):
        return {}
    if not versions:  # not tracked where it lies
        return {}
    out = {}
    for name, now in _entries(yaml.safe_load(path.read_text(encoding="utf-8"))).items():
        if versions[0][2].get(name) != now:
            out[name] = {"commit": "uncommitted"}
            continue
        i = 0
        while i + 1 < len(versions) and versions[i + 1][2].get(name) == now:
            i += 1
        out[name] = {"commit": versions[i][0], "date": versions[i][1]}
    return out


def rules_shown(names: list[str]) -> list[dict[str, Any]]:
    """The rows of the report's rules table for the rules ``names`` (shared rules and
    judged claims, in report order): statement, rule, tolerances and last change."""
    hist = rule_history()
    rows = []
    for n in dict.fromkeys(names):
        e = entry(n)
        rows.append({"name": n, "claim": e.get("claim", "(shared by several claims)"),
                     "rule": rule_text(n), "tolerances": dict(e.get("tolerances") or {}),
                     "last_changed": hist.get(n)})
    return rows
