"""The analysis context and the result format every analysis returns.

:class:`Context` holds the resolved reproduction config, the loaded tables and the
shared cross-validation store; :func:`table`, :func:`row` and :func:`cell` build the
tables the report renders (each cell: our value, its spread over folds, the paper's
value).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from navfail.data.load import load_table
from navfail.data.table import FeatureTable
from navfail.experiments.runs import CVRun, cv_predictions
from navfail.experiments.spec import RunSpec

LIFT = "hsr_lift"


# ---------------------------------------------------------------- the context


class Context:
    """Resolved reproduction config, loaded tables and the run cache."""

    def __init__(self, cfg: dict[str, Any], store: Path, fig_dir: Path) -> None:
        self.cfg = cfg
        self.seed = int(cfg["seed"])
        self.n_folds = int(cfg["n_folds"])
        self.store = Path(store)
        self.fig_dir = Path(fig_dir)
        self._tables: dict[str, FeatureTable] = {}
        #: data configs an analysis derives (simulator variants), kept out of ``cfg`` so
        #: they never enter another analysis's store key
        self.derived_data: dict[str, dict[str, Any]] = {}
        #: fit + predict seconds of every cross-validation used, as first computed
        self.cv_seconds: dict[RunSpec, float] = {}

    def table(self, data: str) -> FeatureTable:
        if data not in self._tables:
            spec = self.derived_data.get(data) or self.cfg["data"][data]
            self._tables[data] = load_table(spec, self.seed, self.cfg["paths"]["cache_dir"])
        return self._tables[data]

    def spec(self, data: str, model: str, scheme: str, params: dict | None = None,
             **kw: Any) -> RunSpec:
        """The run of ``model`` under ``scheme`` on ``data``; weighting defaults from
        ``configs/weighting/<scheme>.yaml``, as ``scripts/train.py`` reads them."""
        base = self.cfg["weightings"][scheme].get("params") or {}
        return RunSpec.build(data=data, table=self.table(data), model=model,
                             model_cfg=self.cfg["models"][model], scheme=scheme,
                             params=dict(base) | dict(params or {}), n_folds=self.n_folds,
                             seed=self.seed, **kw)

    def run(self, data: str, model: str, scheme: str, params: dict | None = None,
            **kw: Any) -> CVRun:
        spec = self.spec(data, model, scheme, params, **kw)
        run = cv_predictions(spec, self.table(data), store=self.store / "runs")
        self.cv_seconds[spec] = sum(s["fit"] + s["predict"] for s in run.seconds)
        return run

    @property
    def analysis(self) -> dict[str, Any]:
        return self.cfg["analyses"]


# ---------------------------------------------------------------- tables and cells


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
