"""``REPRODUCTION.md`` and tidy CSV/JSON tables from the analyses' results.

Every cell prints ours (with its spread over folds), the paper's value and the
difference ``ours - paper``. The verdicts are computed from the results by
:func:`study.analyses.verdicts` (each claim beside its analysis), never
typed by hand; this module only renders them.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

from navfail.checks import ConfigError
from navfail.files import write_csv, write_json

COUNTS = ("missed_cost", "missed_collision_cost", "d_missed", "collisions",
          "near_miss_steps", "rank", "folds_same_sign_as_paper", "normal", "path_deviation",
          "near_miss", "collision", "episodes_in_contact", "contacts_ci_lo", "contacts_ci_hi",
          "n_calibration_episodes", "deployments")


def fmt(metric: str, x: float | None) -> str:
    """A number as the report prints it (ASCII minus, so every cell parses)."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    if metric in COUNTS or abs(x) >= 100:
        return f"{x:,.0f}"
    if metric.endswith("_p"):
        return f"{x:.2g}" if x >= 1e-4 else f"{x:.1e}"
    if metric.startswith("ms_"):
        return f"{x:.5f}"
    if metric.startswith("risk_"):  # per-tick risks are a few thousandths
        return f"{x:.4f}"
    if metric.endswith("_s") or metric.endswith("_s_per_fold"):
        return f"{x:.2f}"
    return f"{x:.3f}"


def fmt_cell(metric: str, c: dict[str, float | None]) -> str:
    s = fmt(metric, c["ours"])
    if c.get("std") is not None and not math.isnan(c["std"]) and c["ours"] is not None:
        s += f" ± {fmt(metric, c['std'])}"
    if c.get("paper") is not None:
        d = None if c["ours"] is None or math.isnan(c["ours"]) else c["ours"] - c["paper"]
        sign = "+" if d is not None and d >= 0 else ""
        s += f" (paper {fmt(metric, c['paper'])}, Δ {sign}{fmt(metric, d)})"
    return s


def markdown_table(t: dict[str, Any]) -> str:
    head = "| " + " | ".join(t["labels"] + t["metrics"]) + " |"
    lines = [f"**{t['title']}**", "", head,
             "|" + "---|" * (len(t["labels"]) + len(t["metrics"]))]
    for r in t["rows"]:
        vals = [r["labels"][k] for k in t["labels"]]
        vals += [fmt_cell(m, r["cells"][m]) if m in r["cells"] else "" for m in t["metrics"]]
        lines.append("| " + " | ".join(vals) + " |")
    if t.get("note"):
        lines += ["", t["note"]]
    return "\n".join(lines)


def tidy_rows(analysis: str, name: str, t: dict[str, Any]) -> list[dict[str, Any]]:
    """One record per (row, metric): ours, std, paper, difference."""
    out = []
    for r in t["rows"]:
        for m in t["metrics"]:
            c = r["cells"].get(m)
            if c is None:
                continue
            diff = (c["ours"] - c["paper"] if c["paper"] is not None and c["ours"] is not None
                    else None)
            out.append({"analysis": analysis, "table": name,
                        "row": "; ".join(f"{k}={v}" for k, v in r["labels"].items()),
                        "metric": m, "ours": c["ours"], "std": c["std"],
                        "paper": c["paper"], "diff": diff})
    return out


def write_tables(results: dict[str, dict], out_dir: Path) -> list[Path]:
    """``tables/<analysis>__<table>.csv`` and ``.json`` for every table."""
    paths = []
    for analysis, res in results.items():
        for name, t in res.get("tables", {}).items():
            recs = tidy_rows(analysis, name, t)
            base = out_dir / "tables" / f"{analysis}__{name}"
            write_csv(base.with_suffix(".csv"), recs, ["analysis", "table", "row", "metric",
                                                       "ours", "std", "paper", "diff"])
            paths += [base.with_suffix(".csv"), write_json(base.with_suffix(".json"), recs)]
        # an analysis's own wide tables (one record per condition, named columns)
        for name, tidy in res.get("tidy", {}).items():
            base = out_dir / "tables" / f"{analysis}__{name}"
            write_csv(base.with_suffix(".csv"), tidy["records"], tidy["columns"])
            paths += [base.with_suffix(".csv"),
                      write_json(base.with_suffix(".json"), tidy["records"])]
    return paths


# ---------------------------------------------------------------- verdicts


# ---------------------------------------------------------------- the report


def published_verdicts(md: str) -> dict[str, str]:
    r"""Each claim's status in a rendered report's verdict table.

    >>> published_verdicts("## Verdicts on the paper's claims\n\n| claim | verdict | "
    ...                    "evidence |\n|---|---|---|\n| A holds. | **holds** | e |\n")
    {'A holds.': 'holds'}
    """
    part = md.split("## Verdicts on the paper's claims", 1)
    if len(part) < 2:
        return {}
    body = part[1].split("\n## ", 1)[0].split("\n### ", 1)[0]
    return {m[1]: m[2] for m in re.finditer(r"^\| (.+?) \| \*\*(.+?)\*\* \| ", body,
                                           flags=re.M)}


def confirmation(published: dict[str, str], judged: list[dict[str, str]]
                 ) -> list[dict[str, str]]:
    """Claim by claim: the published status, this run's, and whether they agree."""
    return [{"claim": v["claim"], "published": published.get(v["claim"], "not published"),
             "here": v["status"],
             "confirmed": "yes" if published.get(v["claim"]) == v["status"] else "no"}
            for v in judged]


def render(results: dict[str, dict], verdicts: list[dict[str, str]],
           sections: list[tuple[str, str]], meta: dict[str, Any], figure_dir: str,
           gain_rule: str = "", rule_changes: list[dict[str, str]] | None = None,
           rules: list[dict[str, Any]] | None = None) -> str:
    """The whole report as Markdown: the ``gain_rule`` and the ``verdicts``
    (:mod:`study.analyses.verdicts`), then
    the tables of each analysis in ``sections`` (``(name, title)``, report order, from
    :data:`study.analyses.REGISTRY`); figures are linked under
    ``figure_dir``; ``rules`` (:func:`study.claims.rules_shown`)
    and ``rule_changes`` (each a ``date``, ``claims``, ``change`` and ``why``) are listed
    after the verdicts."""
    out = ["# Reproduction of Ferzana, *Adaptive Cost-Sensitive Machine Learning for "
           "Autonomous Robot Navigation Failure Prediction*", "",
           *([f"> **{meta['banner']}**", ""] if meta.get("banner") else []),
           f"Generated by `{meta['command']}` (profile `{meta['profile']}`, seed "
           f"{meta['seed']}, {meta['n_folds']} folds). Do not edit by hand.", "",
           f"Each cell: **ours** ± {meta.get('spread', 'std over folds')} (paper value, "
           "Δ = ours - paper). Missed "
           "costs are per test fold. Where the paper gives no value the cell has ours only. "
           "Every table with a recall gain has the FPR beside it and the two trivial rows "
           "(predict all positive, predict all negative). Deviations from the paper's method "
           "are listed in `docs/deviations.md`.", ""]
    vs = verdicts
    if vs:
        out += [gain_rule, ""]
        if meta.get("seeds_rule"):
            out += [meta["seeds_rule"], ""]
        out += ["## Verdicts on the paper's claims", "",
                *([f"Judged on the `{meta['profile']}` profile: {meta['banner']}.", ""]
                  if meta.get("banner") else []),
                "| claim | verdict | evidence (ours vs paper) |", "|---|---|---|"]
        out += [f"| {v['claim']} | **{v['status']}** | {v['evidence']} |" for v in vs]
        out.append("")
    if meta.get("confirmation"):
        rows = meta["confirmation"]
        same = sum(r["confirmed"] == "yes" for r in rows)
        out += ["## Confirmation on untouched seeds", "",
                f"Against the verdicts published in `{meta['confirm_against']}`: {same} of "
                f"{len(rows)} claims get the same verdict here.", "",
                "| claim | published | here | same |", "|---|---|---|---|"]
        out += [f"| {r['claim']} | {r['published']} | {r['here']} | {r['confirmed']} |"
                for r in rows]
        out.append("")
    if vs and rules:
        dated = [r for r in rules if r["last_changed"]]
        out += ["### Rules", "", "Each verdict's rule, from one file "
                "(`study/claims.yaml`, which the verdict code reads "
                "its tolerances from), with the commit where the rule, its statement or its "
                "tolerances last changed in that file; a change to a verdict's logic in the "
                "code is listed under Rule changes. "
                + ("" if dated else "No git history was available to this run, so no "
                   "commit is given. ")
                + "The rules were written into that file on 2026-12-24 from the verdict "
                "code; a change before then is in the next table.", "",
                "| claim | rule | tolerances | last changed |", "|---|---|---|---|"]
        for r in rules:
            tol = ", ".join(f"{k} = {v:g}" for k, v in r["tolerances"].items()) or "-"
            lc = r["last_changed"] or {}
            when = (f"`{lc['commit']}` ({lc['date']})" if lc.get("date")
                    else lc.get("commit", "-"))
            out.append(f"| {r['claim']} | {r['rule']} | {tol} | {when} |")
        out.append("")
    if vs and rule_changes:
        out += ["### Rule changes", "", "Every change to a verdict rule made after that rule "
                "had given a verdict, so after its numbers were known.", "",
                "| when | claims | change | why |", "|---|---|---|---|"]
        out += [f"| {r['date']} | {r['claims']} | {r['change']} | {r['why']} |"
                for r in rule_changes]
        out.append("")
    for name, title in sections:
        if name not in results:
            continue
        res = results[name]
        out += [f"## {title}", ""]
        for t in res.get("tables", {}).values():
            out += [markdown_table(t), ""]
        for fig in res.get("figures", []):
            out += [f"![{fig}]({figure_dir}/{fig})", ""]
    out += ["## Run time and memory", "",
            "| analysis | wall s when computed | fit + predict s of the cross-validations it "
            "uses | peak memory of the run so far when computed (MB) | reused from the store |",
            "|---|---|---|---|---|"]
    for name, _ in sections:
        if name in results:
            r = results[name]
            out.append(f"| {name} | {r.get('seconds', float('nan')):.1f} | "
                       f"{r.get('cv_seconds', 0.0):.1f} | "
                       f"{fmt('peak_rss_mb', r.get('peak_rss_mb'))} | "
                       f"{'yes' if r.get('reused') else 'no'} |")
    out += ["", "Cross-validations are shared through the store, so an analysis computed "
            "after another one found its runs ready: its wall time is then short, while the "
            "third column keeps what those runs cost when they were first trained "
            "(shared runs count in every analysis that uses them). The peak memory is the "
            "resident peak of the invocation that computed the analysis, up to its end: the "
            "first analysis at which it jumps is the one that needed the memory.",
            ""]
    if any(not r.get("reused") for r in results.values()):
        out += [f"This invocation took {meta['wall_s']:.0f} s with a peak resident memory "
                f"of {meta['peak_rss_mb']:,.0f} MB on {meta['machine']}.", ""]
    else:
        out += [f"This invocation computed nothing: it assembled the stored results in "
                f"{meta['wall_s']:.0f} s on {meta['machine']} (each analysis's own time is "
                "in the table above).", ""]
    return "\n".join(out)


_RUN_TIME = "## Run time and memory"


def _sections(md: str) -> tuple[str, list[tuple[str, str]]]:
    """The text before the first ``## `` heading, and each ``## `` section as
    ``(heading line, whole text)``."""
    parts = re.split(r"(?m)^(?=## )", md)
    head = parts[0] if not parts[0].startswith("## ") else ""
    return head, [(p.splitlines()[0], p) for p in parts if p.startswith("## ")]


def _merge_rows(published: str, part: str) -> str:
    """``published`` with each table row of ``part`` put in: a row whose first cell a row
    of the same table (the same header line) has replaces it; a new row goes after that
    table's last row. A table of ``part`` that ``published`` lacks is left out."""
    lines = published.split("\n")
    plines = part.split("\n")
    for i, line in enumerate(plines):
        if not (line.startswith("| ") and i + 1 < len(plines)
                and plines[i + 1].startswith("|---")):
            continue
        rows = []
        for r in plines[i + 2:]:
            if not r.startswith("| "):
                break
            rows.append(r)
        if line not in lines:
            continue
        at = lines.index(line) + 2
        end = at
        while end < len(lines) and lines[end].startswith("| "):
            end += 1
        table = lines[at:end]
        for r in rows:
            key = r.split(" | ", 1)[0]
            same = [k for k, old in enumerate(table) if old.split(" | ", 1)[0] == key]
            if same:
                table[same[0]] = r
            else:
                table.append(r)
        lines[at:end] = table
    return "\n".join(lines)


def _number(heading: str) -> float:
    m = re.match(r"## (\d+)\. ", heading)
    return float(m.group(1)) if m else float("inf")


def splice(published: str, part: str) -> str:
    """A published report with the analyses of ``part`` (a report of some analyses only,
    :func:`render`) put in: each of their sections replaces its namesake or is inserted in
    report order; their verdict, rule and run-time rows replace or join the published
    tables; every other section stays as published.

    >>> pub = ("# R\\n\\n## Verdicts on the paper's claims\\n\\n| claim | verdict |\\n|---|---|\\n"
    ...        "| A | **holds** |\\n\\n## 1. One\\n\\nold\\n\\n## 3. Three\\n\\nkept\\n")
    >>> part = ("# R\\n\\n## Verdicts on the paper's claims\\n\\n| claim | verdict |\\n"
    ...         "|---|---|\\n| B | **holds** |\\n\\n## 2. Two\\n\\nnew\\n")
    >>> print(splice(pub, part))  # doctest: +NORMALIZE_WHITESPACE
    # R
    <BLANKLINE>
    ## Verdicts on the paper's claims
    <BLANKLINE>
    | claim | verdict |
    |---|---|
    | A | **holds** |
    | B | **holds** |
    <BLANKLINE>
    ## 1. One
    <BLANKLINE>
    old
    <BLANKLINE>
    ## 2. Two
    <BLANKLINE>
    new
    <BLANKLINE>
    ## 3. Three
    <BLANKLINE>
    kept
    <BLANKLINE>
    """
    head, pub = _sections(published)
    _, new = _sections(part)
    out = dict(pub)
    order = [h for h, _ in pub]
    for heading, text in new:
        if heading in out and (heading.startswith("## Verdicts") or heading == _RUN_TIME):
            out[heading] = _merge_rows(out[heading], text)
        elif heading in out:
            out[heading] = text.rstrip("\n") + "\n\n"
        elif _number(heading) < float("inf"):
            later = [h for h in order if _number(heading) < _number(h) < float("inf")
                     or h == _RUN_TIME]
            order.insert(order.index(later[0]) if later else len(order), heading)
            out[heading] = text.rstrip("\n") + "\n\n"
    return (head + "".join(out[h] for h in order)).rstrip("\n") + "\n"


def generated_block(name: str) -> tuple[str, str]:
    """The two marker lines around the block of a document that analysis ``name``
    writes when it is published."""
    return (f"<!-- generated by `python -m study.reproduce analysis={name} publish=true`: "
            "edit the analysis, not this block -->",
            f"<!-- end of the block of analysis={name} -->")


def replace_block(doc: str, name: str, block: str, where: str = "the document") -> str:
    """``doc`` with analysis ``name``'s marked block replaced by ``block``.

    >>> begin, end = generated_block("x")
    >>> replace_block(f"a\\n{begin}\\nold\\n{end}\\nb\\n", "x", "new").splitlines()[2]
    'new'
    """
    begin, end = generated_block(name)
    if doc.count(begin) != 1 or doc.count(end) != 1 or doc.index(begin) > doc.index(end):
        raise ConfigError(f"{where}: no block of {name} to rewrite (one '{begin}' line, then "
                         f"one '{end}' line)")
    before, rest = doc.split(begin, 1)
    return f"{before}{begin}\n{block.strip()}\n{end}{rest.split(end, 1)[1]}"
