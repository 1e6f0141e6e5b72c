"""The analysis context: the resolved reproduction config, the loaded tables and the
shared cross-validation store (every run a :class:`~navfail.training.spec.RunSpec`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from navfail.data.load import load_table
from navfail.data.table import FeatureTable
from navfail.training.runs import CVRun, cv_predictions
from navfail.training.spec import RunSpec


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
        #: the cross-validations the running analysis declared (``Analysis.runs``): it
        #: may read no other; None outside :func:`~study.analyses.run_analysis`
        self.declared: frozenset[RunSpec] | None = None
        #: the cross-validations read so far, in order
        self.read: list[RunSpec] = []

    def data_config(self, data: str) -> dict[str, Any]:
        """The data config of ``data``: a derived one (a simulator variant) or the run's."""
        return self.derived_data.get(data) or self.cfg["data"][data]

    def table(self, data: str) -> FeatureTable:
        if data not in self._tables:
            self._tables[data] = load_table(self.data_config(data), self.seed,
                                            self.cfg["paths"]["cache_dir"])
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
        """The cross-validation :meth:`spec` names, from the store or computed now."""
        spec = self.spec(data, model, scheme, params, **kw)
        if self.declared is not None and spec not in self.declared:
            raise RuntimeError(f"the analysis reads a cross-validation it does not declare "
                               f"in its runs(): {spec}")
        self.read.append(spec)
        run = cv_predictions(spec, self.table(data), store=self.store / "runs")
        self.cv_seconds[spec] = sum(s["fit"] + s["predict"] for s in run.seconds)
        return run

    @property
    def analysis(self) -> dict[str, Any]:
        return self.cfg["analyses"]
