"""The ``scripts/reproduce.py`` job: run the chosen analyses, write the report.

Each analysis result is stored as JSON under ``<cache>/reproduce/analyses``,
keyed by a hash of the config it depends on (data, models, seed, folds and the
analysis settings); cross-validations are stored under ``<cache>/reproduce/runs``
(:mod:`navfail.experiments.runs`). A re-run reuses both unless the config
changed or ``force=true``; an interrupted run resumes from what was finished.
Parallel analyses (``-m analysis=a,b hydra/launcher=joblib``) share the store,
and ``analysis=report`` assembles whatever it holds for the current config.
"""

from __future__ import annotations

import hashlib
import json
import logging
import platform
import resource
import shutil
import sys
import time
from pathlib import Path
from typing import Any

from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from navfail.cli import write_json
from navfail.experiments.analyses import ANALYSES, Context, run_analysis
from navfail.report.reproduction import SECTIONS, render, write_tables

log = logging.getLogger(__name__)

#: bump when an analysis's output changes meaning, so stored results are recomputed
RESULTS_VERSION = 1
ORDER = [name for name, _ in SECTIONS]


def select(analysis: Any) -> tuple[list[str], bool]:
    """``(names, compute)`` for the ``analysis`` setting; ``report`` computes nothing."""
    if analysis in ("all", "report"):
        return list(ORDER), analysis == "all"
    names = [analysis] if isinstance(analysis, str) else list(analysis)
    bad = [n for n in names if n not in ANALYSES]
    if bad or not names:
        raise ValueError(f"analysis: unknown {bad[0] if bad else names!r}; allowed: all, "
                         f"report, {', '.join(ORDER)} (or a list of them)")
    return [n for n in ORDER if n in names], True


def code_digest() -> str:
    """SHA-256 of the navfail source that computes results: a change there recomputes the
    analyses (their cross-validations are still reused when the data did not change).
    Rendering (``navfail.report``) and this orchestration are left out: the report is
    re-rendered on every invocation."""
    h = hashlib.sha256()
    root = Path(__file__).resolve().parents[1]
    skip = {Path(__file__).resolve()}
    for f in sorted(root.rglob("*.py")):
        if f.resolve() in skip or f.relative_to(root).parts[0] == "report":
            continue
        h.update(str(f.relative_to(root)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def analysis_key(cfg: dict[str, Any], name: str, code: str = "") -> str:
    """Hash of what analysis ``name`` depends on (the closed loop's settings only matter
    to the closed loop)."""
    analyses = {k: v for k, v in cfg["analyses"].items()
                if k != "closed_loop" or name == "closed_loop"}
    blob = {"name": name, "data": cfg["data"], "models": cfg["models"], "seed": cfg["seed"],
            "n_folds": cfg["n_folds"], "analyses": analyses, "v": RESULTS_VERSION,
            "code": code}
    return hashlib.sha256(json.dumps(blob, sort_keys=True, default=str).encode()
                          ).hexdigest()[:16]


def _load_result(path: Path) -> dict[str, Any] | None:
    if not path.exists():
        return None
    try:
        res = json.loads(path.read_text())
        if not isinstance(res, dict) or "tables" not in res:
            raise ValueError("no tables")
        return res
    except (ValueError, OSError) as e:
        log.warning("discarding unreadable stored result %s (%s); recomputing", path, e)
        path.unlink(missing_ok=True)
        return None


def reproduce(cfg: DictConfig) -> Path:
    """Run the configured analyses and write the report; returns the run folder."""
    t0 = time.perf_counter()
    c = OmegaConf.to_container(cfg, resolve=True)
    names, compute = select(c["analysis"])
    out_dir = Path(HydraConfig.get().runtime.output_dir)
    store = Path(c["paths"]["cache_dir"]) / "reproduce"
    results: dict[str, dict] = {}
    code = code_digest()
    for name in names:
        key = analysis_key(c, name, code)
        path = store / "analyses" / f"{name}-{key}.json"
        fig_dir = store / "figures" / f"{name}-{key}"
        res = None if c["force"] else _load_result(path)
        if res is not None:
            res["reused"] = True
        elif compute:
            print(f"[reproduce] {name} ...", flush=True)
            res = run_analysis(name, Context(c, store, fig_dir))
            write_json(path, res)
            print(f"[reproduce] {name} done in {res['seconds']:.1f} s", flush=True)
            res["reused"] = False
        else:
            print(f"[reproduce] {name}: nothing stored for this config, skipped", flush=True)
            continue
        for fig in res.get("figures", []):
            (out_dir / "figures").mkdir(parents=True, exist_ok=True)
            shutil.copyfile(fig_dir / fig, out_dir / "figures" / fig)
        results[name] = res
    write_tables(results, out_dir)
    write_json(out_dir / "results.json", results)
    meta = {"command": "python scripts/reproduce.py" + "".join(
                f" {a}" for a in sys.argv[1:] if not a.startswith("hydra.")),
            "profile": c.get("profile_name", "default"), "seed": c["seed"],
            "n_folds": c["n_folds"], "wall_s": time.perf_counter() - t0,
            # ru_maxrss is KiB on Linux, bytes on macOS
            "peak_rss_mb": max(resource.getrusage(who).ru_maxrss for who in
                               (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN))
            / (1024 ** 2 if sys.platform == "darwin" else 1024),
            "machine": f"{platform.machine()} with {_cpus()} CPU cores"}
    (out_dir / "REPRODUCTION.md").write_text(render(results, meta, "figures"))
    if c["publish"]:
        docs = Path(c["paths"]["root_dir"]) / "docs"
        figs = docs / "figures" / "reproduction"
        figs.mkdir(parents=True, exist_ok=True)
        for f in (out_dir / "figures").glob("*.png"):
            shutil.copyfile(f, figs / f.name)
        tmp = docs / "REPRODUCTION.md.tmp"
        tmp.write_text(render(results, meta, "figures/reproduction"))
        tmp.replace(docs / "REPRODUCTION.md")
    print(f"report: {out_dir / 'REPRODUCTION.md'}")
    return out_dir


def _cpus() -> int:
    import os

    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
