"""The reproduction (``python -m study.reproduce``): run the chosen analyses, write the
report.

Each analysis result is stored as JSON under ``<cache>/reproduce/analyses``,
keyed by a hash of the config it depends on (data, models, seed, folds and the
analysis settings); cross-validations are stored under ``<cache>/reproduce/runs``
(:mod:`navfail.training.runs`). A re-run reuses both unless the config
changed or ``force=true``; an interrupted run resumes from what was finished.
Parallel analyses (``-m analysis=a,b hydra/launcher=joblib``) share the store,
and ``analysis=report`` assembles whatever it holds for the current config.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import platform
import resource
import sys
import time
from dataclasses import dataclass
from dataclasses import field as _field
from pathlib import Path
from typing import Any

from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from navfail.checks import (
    ConfigError,
    check_bool,
    check_choice,
    check_int,
    check_list,
    check_number,
    check_path,
    reject_unknown,
)
from navfail.data.logs import Labels
from navfail.files import copy_file, jsonable, write_json, write_text
from navfail.jobs import hydra_job
from navfail.labels import check_costs
from navfail.models.factory import estimator_factory, is_rule
from navfail.sim import SimConfig
from navfail.training.runs import run_path
from study import configs_dir, launchers, over_seeds
from study.analyses import (
    ANALYSES,
    NAMES,
    REGISTRY,
    declared_runs,
    run_analysis,
    sections,
    verdicts,
)
from study.analyses.context import Context
from study.analyses.verdicts import GAIN_RULE, RULE_CHANGES
from study.claims import registry, rules_shown
from study.launchers import LauncherSettings, task_threads
from study.report.reproduction import (
    confirmation,
    published_verdicts,
    render,
    replace_block,
    splice,
    write_tables,
)

log = logging.getLogger(__name__)
#: What the quick profile's report and console say first.
QUICK_BANNER = ("quick profile: for trying the pipeline, not for conclusions (a few hundred "
                "episodes, 3 folds, few trees and epochs)")

#: bump when an analysis's output changes meaning, so stored results are recomputed
RESULTS_VERSION = 2  # 2: results stored with their content hash


def select(analysis: Any, optional: Any = ()) -> tuple[list[str], bool]:
    """``(names, compute)`` for the ``analysis`` setting; ``report`` computes nothing;
    ``all`` and ``report`` leave out the ``optional`` analyses (run them by name)."""
    skip = set(check_list("optional_analyses", optional if optional is not None else []))
    bad = sorted(skip - set(NAMES))
    if bad:
        raise ConfigError(f"optional_analyses: unknown {bad[0]!r}; allowed: "
                          f"{', '.join(NAMES)}")
    if analysis in ("all", "report"):
        return [n for n in NAMES if n not in skip], analysis == "all"
    names = [analysis] if isinstance(analysis, str) else check_list("analysis", analysis)
    bad = [n for n in names if n not in NAMES]
    if bad or not names:
        raise ConfigError(f"analysis: unknown {bad[0] if bad else names!r}; allowed: all, "
                         f"report, {', '.join(NAMES)} (or a list of them)")
    return [n for n in NAMES if n in names], True


def code_digest() -> str:
    """SHA-256 of the navfail source that computes results: a change there recomputes the
    analyses (their cross-validations are still reused when the data did not change).
    Rendering (``navfail.report``), the verdicts, their registry of rules
    (``claims.py``, ``claims.yaml``) and this orchestration are left out: the report and
    its verdicts are recomputed on every invocation."""
    h = hashlib.sha256()
    root = Path(__file__).resolve().parents[1]
    skip = {Path(__file__).resolve(), *(root / "experiments" / "analyses" / f
                                        for f in ("verdicts.py", "claims.py"))}
    for f in sorted(root.rglob("*.py")):
        if f.resolve() in skip or f.relative_to(root).parts[0] == "report":
            continue
        h.update(str(f.relative_to(root)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def _numbers(name: str, values: Any, low: float, high: float = math.inf) -> list[float]:
    """Each entry of the list setting ``name`` within ``[low, high]``."""
    return [check_number(name, v, low, high) for v in check_list(name, values)]


def _names(name: str, values: Any, allowed: list[str], what: str = "model") -> None:
    for m in check_list(name, values, min_len=1):
        if m not in allowed:
            raise ConfigError(f"{name}: unknown {what} {m!r}; allowed: {', '.join(allowed)}")


def check_registry() -> None:
    """``claims.yaml`` against the verdicts the analyses judge, before any work: a claim
    renamed or removed on one side only is named (the file itself is checked whole when
    it loads)."""
    judged = {c.__name__.removeprefix("claim_") for a in REGISTRY for c in a.claims}
    listed = set(registry()["claims"])
    if judged - listed:
        raise ConfigError(f"claims.yaml: no entry for the judged claim(s) "
                          f"{', '.join(sorted(judged - listed))} (a claim renamed or removed "
                          f"by hand?); entries it has that no verdict judges: "
                          f"{', '.join(sorted(listed - judged)) or 'none'}")
    if listed - judged:
        raise ConfigError(f"claims.yaml: claims.{sorted(listed - judged)[0]} is judged by no "
                          "verdict (claim_<name> in study/analyses/verdicts.py); remove it or "
                          "name it as its verdict is named")


def check_config(c: dict[str, Any]) -> None:
    """Validate the reproduction settings before any work, naming the field."""
    from navfail.weighting import DEFAULTS
    from study.analyses.families import families_config
    from study.analyses.simulator import closed_loop_config
    from study.closed_loop import check_config as check_closed_loop
    from study.closed_loop.families import check_config as check_families

    check_registry()
    check_int("seed", c["seed"], low=0)
    seeds = check_list("layout_seeds", c.get("layout_seeds") or [])
    for s in seeds:
        check_int("layout_seeds", s, low=0)
    if len(set(seeds)) != len(seeds):
        raise ConfigError(f"layout_seeds: {seeds} repeats a seed; give each map seed once")
    if c.get("confirm_against") is not None:
        against = check_path("confirm_against", c["confirm_against"])
        if not against.is_file():
            raise ConfigError(f"confirm_against: {against} is not a file; give a published "
                              "REPRODUCTION.md (docs/REPRODUCTION.md)")
        try:
            published = published_verdicts(against.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError) as e:
            raise ConfigError(f"confirm_against: {against} cannot be read as a report "
                              f"({type(e).__name__})") from None
        if not published:
            raise ConfigError(f"confirm_against: {against} is not a published report: it "
                              "has no verdict table (\"## Verdicts on the paper's claims\" "
                              "with a **status** per claim); give a REPRODUCTION.md that "
                              "python -m study.reproduce wrote (docs/REPRODUCTION.md)")
    check_int("n_folds", c["n_folds"], low=2)
    for flag in ("force", "publish"):
        check_bool(flag, c[flag])
    if c["publish"] and c.get("profile_name", "default") == "quick":
        raise ConfigError("publish: the quick profile is a smoke test on small data; "
                          "docs/REPRODUCTION.md is published from the default profile (or "
                          "your own), never from profile=quick")
    if c["data"].get("logs", {}).get("path"):
        check_path("data.logs.path", c["data"]["logs"]["path"])
    for name, d in c["data"].items():
        if isinstance(d, dict) and d.get("kind", "sim") == "sim" and name != "logs":
            SimConfig.from_dict(d, prefix=f"data.{name}")
    if c["data"].get("logs"):
        Labels.from_dict(c["data"]["logs"].get("labels"), "data.logs.labels")
    a = c["analyses"]
    # the settings blocks of the analyses (and the figure block, "frontier"), and the
    # shared calibration share: a key beyond them is never read (a typo, usually)
    reject_unknown("analyses", a, (*NAMES, "frontier", "cal_fraction", "rules"))
    models = list(c["models"])
    for name, m in c["models"].items():
        try:
            estimator_factory(m)
        except ConfigError as e:
            msg = str(e)
            raise ConfigError(f"models.{name}.{msg.removeprefix('model.')}"
                              if msg.startswith("model.") else f"models.{name}: {msg}"
                              ) from None
    for field in ("models", "uci", "frontier", "unseen_maps", "logs"):
        if "models" in a.get(field, {}):
            _names(f"analyses.{field}.models", a[field]["models"], models)
    if a.get("rules"):
        _names("analyses.rules", a["rules"], models)
    for r in a.get("rules") or []:
        if not is_rule(c["models"][r]):
            raise ConfigError(f"analyses.rules: {r!r} is not a hand rule (a rule model's "
                              "_target_ is navfail.models.RuleEstimator)")
    for field in ("sensitivity", "collision"):
        m = a[field]["model"]
        if m not in models:
            raise ConfigError(f"analyses.{field}.model: unknown model {m!r}; allowed: "
                              f"{', '.join(models)}")
    for field in ("scenarios", "unseen_maps", "logs"):
        if "weightings" in a.get(field, {}):
            _names(f"analyses.{field}.weightings", a[field]["weightings"], list(DEFAULTS),
                   "weighting")
    check_number("analyses.cal_fraction", a["cal_fraction"], 0.01, 0.99)
    _numbers("analyses.matched_fpr.fprs", a["matched_fpr"]["fprs"], 0.0, 1.0)
    _numbers("analyses.frontier.fprs", a["frontier"]["fprs"], 0.0, 1.0)
    _numbers("analyses.sensitivity.lambdas", a["sensitivity"]["lambdas"], 0.0)
    _numbers("analyses.robustness.scales", a["robustness"]["scales"], 0.0)
    for seed in check_list("analyses.scenarios.layout_seeds", a["scenarios"]["layout_seeds"],
                           min_len=1):
        check_int("analyses.scenarios.layout_seeds", seed, low=0)
    for r in check_list("analyses.sensitivity.cost_ratios", a["sensitivity"]["cost_ratios"]):
        check_costs("analyses.sensitivity.cost_ratios",
                    check_list("analyses.sensitivity.cost_ratios", r))
    check_int("analyses.paired.n_boot", a["paired"]["n_boot"], low=1)
    _check_guarantees(a["guarantees"], models)
    lg = a["logs"]
    _check_guarantees({**lg["guarantees"], "runs": [{"model": m, "weightings": lg["weightings"]}
                                                    for m in lg["models"]] or None}, models,
                      "analyses.logs")
    _check_deployment(a["deployment"], c["models"])
    t = a["tuned_threshold"]
    reject_unknown("analyses.tuned_threshold", t, ("weighting", "fp_cost", "rule"))
    check_choice("analyses.tuned_threshold.weighting", t["weighting"],
                 [w for w in DEFAULTS if w != "none"])  # none is the baseline itself
    check_number("analyses.tuned_threshold.fp_cost", t["fp_cost"], 0.0)
    _names("analyses.tuned_threshold.rule", [t["rule"]], a.get("rules") or [], "hand rule")
    try:
        check_closed_loop(closed_loop_config(c))
    except ValueError as e:
        raise ConfigError(f"analyses.closed_loop.{e}") from None
    try:
        check_families(families_config(c))
    except ValueError as e:
        raise ConfigError(f"analyses.families.{e}") from None


def _check_deployment(d: dict[str, Any], models: dict[str, Any]) -> None:
    from navfail.calibration import CRC_LOSSES
    from navfail.weighting import DEFAULTS

    where = "analyses.deployment"
    reject_unknown(where, d, ("model", "weightings", "seeds", "alphas", "methods", "delta",
                              "loss"))
    # the deployment scores every tick's 21 features: the models that read them
    feature_models = [m for m, cfg in models.items()
                      if estimator_factory(cfg)().input_kind == "features"
                      and not is_rule(cfg)]
    check_choice(f"{where}.model", d["model"], feature_models)
    _names(f"{where}.weightings", d["weightings"], list(DEFAULTS), "weighting")
    for s in check_list(f"{where}.seeds", d["seeds"], min_len=2):
        check_int(f"{where}.seeds", s, low=0)
    _numbers(f"{where}.alphas", d["alphas"], 1e-9, 1.0 - 1e-9)
    _names(f"{where}.methods", d["methods"], ["crc", "ltt"], "method")
    for key in ("weightings", "seeds", "alphas", "methods"):
        if len(set(d[key])) != len(d[key]):  # a repeat would count its deployments twice
            raise ConfigError(f"{where}.{key}: {list(d[key])} repeats an entry; give each "
                              "once")
    check_number(f"{where}.delta", d["delta"], 0.0, 1.0, open_low=True, open_high=True)
    check_choice(f"{where}.loss", d["loss"], list(CRC_LOSSES))


def _check_guarantees(g: dict[str, Any], models: list[str],
                      where: str = "analyses.guarantees") -> None:
    from navfail.calibration import CRC_LOSSES
    from navfail.weighting import DEFAULTS

    runs = check_list(f"{where}.runs", g.get("runs"), min_len=1)
    if not all(
            isinstance(r, dict) and set(r) == {"model", "weightings"} for r in runs):
        raise ConfigError(f"{where}.runs: must be a list of {{model: <name>, "
                          "weightings: [<scheme>, ...]}")
    for r in runs:
        m, ws = r["model"], r["weightings"]
        if m not in models:
            raise ConfigError(f"{where}.runs: unknown model {m!r}; allowed: "
                             f"{', '.join(models)}")
        for w in check_list(f"{where}.runs.{m}.weightings", ws, min_len=1):
            if w not in DEFAULTS:
                raise ConfigError(f"{where}.runs.{m}: unknown weighting {w!r}; "
                                 f"allowed: {', '.join(DEFAULTS)}")
    _numbers(f"{where}.alphas", g["alphas"], 1e-9, 1.0 - 1e-9)
    check_number(f"{where}.cal_share", g["cal_share"], 0.01, 0.99)
    for loss in check_list(f"{where}.losses", g["losses"], min_len=1):
        if loss not in CRC_LOSSES:
            raise ConfigError(f"{where}.losses: unknown {loss!r}; allowed: "
                             f"{', '.join(CRC_LOSSES)}")
    check_int(f"{where}.n_splits", g["n_splits"], low=1)
    if g.get("ltt_delta") is not None:
        check_number(f"{where}.ltt_delta", g["ltt_delta"], 0.0, 1.0, open_low=True,
                     open_high=True)


#: Settings and data that only their own analysis reads (kept out of the others' keys).
OWN = {"closed_loop": ("closed_loop", None), "logs": ("logs", "logs"),
       "deployment": ("deployment", None), "tuned_threshold": ("tuned_threshold", None)}


def analysis_key(cfg: dict[str, Any], name: str, code: str = "") -> str:
    """Hash of what analysis ``name`` depends on (the closed loop's settings only matter
    to the closed loop; the episode logs and their settings only to ``logs``, which also
    hashes the log files' bytes, so a rewritten file under the same path recomputes)."""
    analyses = {k: v for k, v in cfg["analyses"].items()
                if k not in OWN or name == k}
    data = {k: v for k, v in cfg["data"].items()
            if k not in {d for a, (_, d) in OWN.items() if d and a != name}}
    blob = {"name": name, "data": data, "models": cfg["models"], "seed": cfg["seed"],
            "n_folds": cfg["n_folds"], "analyses": analyses, "v": RESULTS_VERSION,
            "code": code}
    if name == "logs":
        blob["log_files"] = log_digest(cfg["data"]["logs"].get("path"))
    return hashlib.sha256(json.dumps(blob, sort_keys=True, default=str).encode()
                          ).hexdigest()[:16]


def log_digest(path: str | None) -> list[list[str]]:
    """``[name, SHA-256]`` of each episode-log file under ``path``."""
    if not path:
        return []
    from navfail.data.logs import log_files

    out = []
    for f in log_files(path, "data.logs.path"):
        h = hashlib.sha256()
        with open(f, "rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                h.update(chunk)
        out.append([f.name, h.hexdigest()])
    return out


def _canonical(res: dict[str, Any]) -> str:
    """Key-sorted JSON of ``res`` as it reads back from the store (a JSON round trip first:
    tuples become lists, numeric keys strings), so stored and recomputed forms agree."""
    return json.dumps(json.loads(json.dumps(res, default=jsonable)), sort_keys=True)


def store_result(path: Path, res: dict[str, Any]) -> Path:
    """Write an analysis result with the SHA-256 of its canonical JSON."""
    # the hash reads the key-sorted form; the stored result keeps its order (the report's)
    digest = hashlib.sha256(_canonical(res).encode()).hexdigest()
    return write_json(path, {"sha256": digest, "result": res}, strict=False)  # NaN kept


def check_result_shape(res: Any, fig_dir: Path | None = None) -> None:
    """Raise ``ValueError`` naming the first part of a stored result the report cannot
    read: its tables (title, labels, metrics, rows of labels and cells with a value
    each), facts, figures (present in ``fig_dir``) and run time."""
    def need(ok: bool, what: str) -> None:
        if not ok:
            raise ValueError(what)

    need(isinstance(res, dict), "the result is not a mapping")
    need(isinstance(res.get("tables"), dict), "no tables")
    for name, t in res["tables"].items():
        at = f"table {name!r}"
        need(isinstance(t, dict), f"{at} is not a mapping")
        need(isinstance(t.get("title"), str), f"{at} has no title")
        for key in ("labels", "metrics", "rows"):
            need(isinstance(t.get(key), list), f"{at}: {key} is not a list")
        for i, r in enumerate(t["rows"]):
            need(isinstance(r, dict) and isinstance(r.get("labels"), dict)
                 and isinstance(r.get("cells"), dict), f"{at}, row {i}: no labels and cells")
            need(all(k in r["labels"] for k in t["labels"]), f"{at}, row {i}: a label missing")
            for m, c in r["cells"].items():
                need(isinstance(c, dict) and {"ours", "std", "paper"} <= set(c),
                     f"{at}, row {i}, cell {m!r}: not ours/std/paper")
    need(isinstance(res.get("facts", {}), dict), "facts are not a mapping")
    figs = res.get("figures", [])
    need(isinstance(figs, list) and all(isinstance(f, str) for f in figs),
         "figures are not a list of names")
    if fig_dir is not None:
        for f in figs:
            need((fig_dir / f).is_file(), f"its figure {f} is missing")
    need(isinstance(res.get("seconds", 0.0), int | float), "seconds is not a number")


def _load_result(path: Path, fig_dir: Path | None = None
                 ) -> tuple[dict[str, Any] | None, str | None]:
    """``(stored result, None)``, or ``(None, why not)`` if it is missing, unreadable, of
    the wrong shape (:func:`check_result_shape`), or fails its content hash (edited by hand
    or corrupt): then it is discarded and recomputed, never published."""
    if not path.exists():
        return None, None
    try:
        blob = json.loads(path.read_text())
        if not isinstance(blob, dict) or set(blob) != {"sha256", "result"}:
            raise ValueError("not a navfail result (no content hash)")
        res = blob["result"]
        if hashlib.sha256(_canonical(res).encode()).hexdigest() != blob["sha256"]:
            raise ValueError("content differs from its sha256: edited or corrupt")
        check_result_shape(res, fig_dir)
        return res, None
    except (ValueError, OSError) as e:
        log.warning("discarding stored result %s (%s); recomputing", path, e)
        print(f"[reproduce] discarding stored result {path.name}: {e}", flush=True)
        path.unlink(missing_ok=True)
        return None, f"{path.name} was unusable: {e}"


def reproduce(cfg: DictConfig) -> Path:
    """Run the configured analyses and write the report; returns the run folder."""
    t0 = time.perf_counter()
    c = OmegaConf.to_container(cfg, resolve=True)
    names, compute = select(c["analysis"], c.get("optional_analyses"))
    if "logs" in names and not c["data"]["logs"].get("path"):
        if c["analysis"] not in ("all", "report"):
            raise ConfigError("data.logs.path: analysis logs reads your episode logs; give "
                              "data.logs.path=<file.parquet or folder> (docs/logs.md)")
        names.remove("logs")  # `all`: every analysis that applies
    check_config(c)
    launcher = LauncherSettings.from_dict(c["launcher"])
    out_dir = Path(HydraConfig.get().runtime.output_dir)
    seeds = [int(s) for s in c.get("layout_seeds") or []]
    meta = {"command": "python -m study.reproduce" + "".join(
                f" {a}" for a in sys.argv[1:] if not a.startswith("hydra.")),
            "profile": c.get("profile_name", "default"), "seed": c["seed"],
            "n_folds": c["n_folds"]}
    if meta["profile"] == "quick":
        meta["banner"] = QUICK_BANNER
    if len(seeds) > 1:
        per_seed, judged_per_seed = {}, {}
        configs = {s: over_seeds.with_layout_seed(c, s) for s in seeds}
        todo = {s: names if s == seeds[0] else [n for n in names
                                                if n not in over_seeds.SEED_FREE]
                for s in seeds}
        # one engine for every seed, each seed's tasks handed over before any analysis is
        # computed: the workers go on with the next seed's tasks while this process
        # computes a seed's analyses, instead of waiting at the end of each seed
        with launchers.engine(launcher) as tasks:
            plans = {}
            for s in seeds:
                t_plan = time.perf_counter()
                plans[s] = _plan(configs[s], todo[s], compute, tasks)
                print(f"[reproduce] layout seed {s}: planned in "
                      f"{time.perf_counter() - t_plan:.1f} s", flush=True)
            for s in seeds:
                print(f"[reproduce] layout seed {s}", flush=True)
                per_seed[s] = _collect(plans[s], tasks, launcher, out_dir,
                                       figures=s == seeds[0])
                write_tables(per_seed[s], out_dir / f"seed_{s}")
                judged_per_seed[s] = verdicts(
                    {**{n: r for n, r in per_seed[seeds[0]].items()
                        if n in over_seeds.SEED_FREE}, **per_seed[s]})
        results = over_seeds.merge_results(per_seed)
        judged = over_seeds.combine_verdicts(judged_per_seed)
        meta |= {"spread": "std across layout seeds "
                           f"{', '.join(map(str, seeds))} (ddof = 1)",
                 "seeds_rule": over_seeds.SEEDS_RULE}
        report_name = "REPRODUCTION_SEEDS.md"
    else:  # one seed: the data configs' own, or the one layout_seeds names
        results = _results(over_seeds.with_layout_seed(c, seeds[0]) if seeds else c,
                           names, compute, launcher, out_dir)
        judged = verdicts(results)
        report_name = "REPRODUCTION.md"
    if c.get("confirm_against"):
        report_name = "REPRODUCTION_CONFIRM.md"
        against = check_path("confirm_against", c["confirm_against"])
        published = published_verdicts(against.read_text(encoding="utf-8"))
        root = Path(c["paths"]["root_dir"]).resolve()
        shown = (against.resolve().relative_to(root)
                 if against.resolve().is_relative_to(root) else against)
        meta |= {"confirm_against": str(shown),
                 "confirmation": confirmation(published, judged)}
        for r in meta["confirmation"]:
            print(f"[reproduce] {'same' if r['confirmed'] == 'yes' else 'DIFFERS'}: "
                  f"{r['published']} -> {r['here']}: {r['claim'][:70]}", flush=True)
    rules = rules_shown(["gain", *(["seeds"] if len(seeds) > 1 else []),
                         *(v["name"] for v in judged)])
    write_tables(results, out_dir)
    write_json(out_dir / "results.json", results)
    meta |= {"wall_s": time.perf_counter() - t0, "peak_rss_mb": peak_rss_mb(),
             "machine": f"{platform.machine()} with {_cpus()} CPU cores"}
    write_text(out_dir / report_name,
               render(results, judged, sections(), meta, "figures", GAIN_RULE,
                      RULE_CHANGES, rules))
    if c["publish"]:  # each report with its own figures: REPRODUCTION_SEEDS.md's in
        # figures/reproduction_seeds/, and so on
        docs = Path(c["paths"]["root_dir"]) / "docs"
        fig_rel = f"figures/{report_name.removesuffix('.md').lower()}"
        if len(seeds) > 1 and not c.get("confirm_against") and seeds[0] == int(
                c["data"]["sim"].get("layout_seed", 0)):
            # the first seed's figures are the one-seed report's: link them, once
            fig_rel = "figures/reproduction"
        for f in (out_dir / "figures").glob("*.png"):
            copy_file(f, docs / fig_rel / f.name)
        publish(docs, report_name, render(results, judged, sections(), meta, fig_rel,
                                          GAIN_RULE, RULE_CHANGES, rules),
                results, fig_rel, part=c["analysis"] not in ("all", "report"))
    profile = meta.get("profile", "default")
    for v in judged:  # the verdicts, each with the profile it was judged on
        print(f"[reproduce] {v['status']} ({profile} profile): {v['claim'][:80]}",
              flush=True)
    if profile == "quick":
        print(f"[reproduce] {QUICK_BANNER}", flush=True)
    print(f"report: {out_dir / report_name}")
    return out_dir


def publish(docs: Path, report_name: str, report: str, results: dict[str, dict],
            fig_rel: str, part: bool) -> None:
    """Write ``report`` as ``docs/<report_name>``; a ``part`` (some analyses only) is
    spliced into the published report, which keeps every other section
    (:func:`~study.report.reproduction.splice`). Each analysis's own blocks of other
    documents (``Analysis.docs``) are rewritten from its result, its figures linked under
    ``docs/<fig_rel>``."""
    target = docs / report_name
    texts = {target: splice(target.read_text(encoding="utf-8"), report)
             if part and target.exists() else report}
    for name, res in results.items():
        for doc, block in ANALYSES[name].docs:
            path = docs / doc
            texts[path] = replace_block(texts.get(path) or path.read_text(encoding="utf-8"),
                                        name, block(res, fig_rel), f"docs/{doc}")
    for path, text in texts.items():  # every text made before the first is written
        write_text(path, text)


@dataclass
class _Plan:
    """One config's analyses: where each is stored, what the store holds, what is to be
    computed, and the tasks each waits for."""

    c: dict[str, Any]
    names: list[str]
    compute: bool
    store: Path
    where: dict[str, tuple[Path, Path]]
    stored: dict[str, tuple[dict | None, str | None]]
    todo: list[str]
    needs: dict[str, list[str]] = _field(default_factory=dict)


def _results(c: dict[str, Any], names: list[str], compute: bool,
             launcher: LauncherSettings, out_dir: Path, figures: bool = True
             ) -> dict[str, dict]:
    """Each analysis of ``names``: from the store, or computed (``compute``) through the
    launcher; its figures copied to ``out_dir/figures`` (``figures``)."""
    with launchers.engine(launcher) as tasks:
        return _collect(_plan(c, names, compute, tasks), tasks, launcher, out_dir,
                        figures)


def _plan(c: dict[str, Any], names: list[str], compute: bool,
          tasks: launchers.Engine) -> _Plan:
    """Read what the store holds for ``names`` and hand ``tasks`` what the rest need."""
    store = Path(c["paths"]["cache_dir"]) / "reproduce"
    code = code_digest()
    where = {name: (store / "analyses" / f"{name}-{key}.json",
                    store / "figures" / f"{name}-{key}")
             for name in names for key in [analysis_key(c, name, code)]}
    stored = {name: (None, None) if c["force"] else _load_result(*where[name])
              for name in names}
    plan = _Plan(c, names, compute, store, where, stored,
                 [n for n in names if compute and stored[n][0] is None])
    # the analyses that are one task each first (the closed loop is the longest task),
    # then those whose own cross-validations are long, then the rest in report order
    for n in sorted(plan.todo, key=lambda n: (not ANALYSES[n].standalone,
                                              not ANALYSES[n].long_tasks)):
        plan.needs[n] = submit_tasks(n, c, store, where[n], tasks)
    return plan


def _collect(plan: _Plan, tasks: launchers.Engine, launcher: LauncherSettings,
             out_dir: Path, figures: bool = True) -> dict[str, dict]:
    """Wait for each planned analysis's tasks and compute it (or take it from the store);
    its figures copied to ``out_dir/figures`` (``figures``)."""
    results: dict[str, dict] = {}
    failed: list[str] = []
    for name in plan.names:
        path, fig_dir = plan.where[name]
        res, why = plan.stored[name]
        if name in plan.todo:
            if errors := tasks.wait(plan.needs[name]):
                failed += errors
                continue
            if plan.needs[name] and ANALYSES[name].standalone:  # a worker computed it
                res, why = _load_result(path, fig_dir)
        if res is not None:
            res["reused"] = name not in plan.todo
        elif plan.compute:
            print(f"[reproduce] {name} ...", flush=True)
            with task_threads(launcher.threads_per_task):  # as a worker runs it
                res = compute_analysis(name, plan.c, plan.store, fig_dir, path)
            print(f"[reproduce] {name} done in {res['seconds']:.1f} s (peak memory so "
                  f"far {res['peak_rss_mb']:,.0f} MB)", flush=True)
            res["reused"] = False
        else:
            print(f"[reproduce] {name}: nothing {'usable ' if why else ''}stored for "
                  f"this config{f' ({why})' if why else ''}, skipped", flush=True)
            continue
        if figures:
            for fig in res.get("figures", []):
                copy_file(fig_dir / fig, out_dir / "figures" / fig)
        results[name] = res
    if failed:
        raise RuntimeError(f"{len(failed)} tasks failed (what finished is stored: a re-run "
                           "computes only the rest): " + "; ".join(failed))
    return results


def compute_analysis(name: str, c: dict[str, Any], store: Path, fig_dir: Path,
                     path: Path) -> dict[str, Any]:
    """Compute analysis ``name`` and store its result at ``path`` (also what a launcher's
    worker runs for an analysis that reads no cross-validation)."""
    res = run_analysis(name, Context(c, store, fig_dir))
    res["peak_rss_mb"] = peak_rss_mb()  # of the process so far: which analysis peaks
    try:
        store_result(path, res)
    except OSError as e:  # a full disk or read-only store: keep the result
        log.warning("could not store %s (%s); the report still uses it", path, e)
    return res


def submit_tasks(name: str, c: dict[str, Any], store: Path, where: tuple[Path, Path],
                 tasks: launchers.Engine) -> list[str]:
    """Hand the engine ``tasks`` what analysis ``name`` needs computed; the keys to wait
    for. An analysis that reads no cross-validation (the closed loop) is one task when the
    engine runs tasks beside each other; any other analysis declares the
    cross-validations it reads (:func:`~study.analyses.declared_runs`), and each one the
    store lacks is one task. An engine without workers of its own
    (``launcher.workers=1``) gets nothing: the analysis fits what it reads itself."""
    path, fig_dir = where
    if not tasks.settings.parallel:
        return []
    if ANALYSES[name].standalone:
        return [tasks.submit(launchers.AnalysisTask(name, json.dumps(c, default=str),
                                                    str(store), str(fig_dir), str(path),
                                                    compute_analysis))]
    ctx = Context(c, store, fig_dir)
    return [tasks.submit(launchers.CVTask(
        spec, json.dumps(ctx.data_config(spec.data), sort_keys=True), int(c["seed"]),
        c["paths"]["cache_dir"], str(store / "runs")))
        for spec in declared_runs(name, ctx)
        if not run_path(spec, ctx.table(spec.data), store / "runs").exists()]


def peak_rss_mb() -> float:
    """Peak resident memory of this process and its finished children, in MB."""
    # ru_maxrss is KiB on Linux, bytes on macOS
    return max(resource.getrusage(who).ru_maxrss for who in
               (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)) / (
        1024 ** 2 if sys.platform == "darwin" else 1024)


def _cpus() -> int:
    import os

    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()


@hydra_job("reproduce", configs_dir)
def main(cfg: DictConfig) -> str:
    """``python -m study.reproduce``: every table and figure of the paper, and what it
    lacks."""
    return str(reproduce(cfg))


if __name__ == "__main__":
    main()
