"""The result format every analysis returns: tables of rows of cells.

Each cell holds our value, its standard deviation over folds and the paper's value;
:func:`table` adds a title, the label and metric columns and a note, and
:mod:`study.report.reproduction` renders them.

>>> cell(0.9, 0.95, 0.01)
{'ours': 0.9, 'std': 0.01, 'paper': 0.95}
"""

from __future__ import annotations

from typing import Any

import numpy as np

from navfail.data.table import FeatureTable

LIFT = "hsr_lift"


def cell(ours: float, paper_value: float | None = None, std: float | None = None
         ) -> dict[str, float | None]:
    return {"ours": opt_float(ours), "std": opt_float(std), "paper": opt_float(paper_value)}


def opt_float(x: Any) -> float | None:
    return None if x is None else float(x)


def table(title: str, labels: list[str], metrics: list[str], rows: list[dict],
          note: str = "", data: FeatureTable | None = None) -> dict[str, Any]:
    """``rows``: ``{"labels": {...}, "cells": {metric: cell}}``; with ``data``, the note
    ends with that table's sample composition."""
    if data is not None:
        c = composition(data)
        note = (f"{note} Samples: {len(data):,} windows = {c['normal']:,} normal, "
                f"{c['path_deviation']:,} path deviation, {c['near_miss']:,} near-miss, "
                f"{c['collision']:,} collision.").strip()
    return {"title": title, "labels": labels, "metrics": metrics, "rows": rows, "note": note}


def row(labels: dict[str, Any], cells: dict[str, dict]) -> dict[str, Any]:
    return {"labels": {k: str(v) for k, v in labels.items()}, "cells": cells}


def summary_cells(summary: dict[str, dict], metrics: list[str],
                  ref: dict[str, float] | None = None) -> dict[str, dict]:
    """Cells of ``metrics`` from an aggregate; ``hsr_lift`` (HSR - FPR) is derived."""
    ref = ref or {}
    cells = {m: cell(summary[m]["mean"], ref.get(m), summary[m]["std"])
             for m in metrics if m != LIFT}
    if LIFT in metrics:
        cells[LIFT] = cell(summary["hsr"]["mean"] - summary["fpr"]["mean"])
    return cells


def composition(t: FeatureTable) -> dict[str, int]:
    """Windows by worst severity ahead: normal, path deviation, near-miss, collision."""
    c = np.bincount(t.severity.astype(np.int64), minlength=4)
    return {"normal": int(c[0]), "path_deviation": int(c[1]), "near_miss": int(c[2]),
            "collision": int(c[3])}
