"""What several analyses share: the two approaches of Tables 1-3, the ablation's
conditions, the trivial rows and the HSR-lift note.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from navfail.data.table import FeatureTable
from navfail.experiments.analyses.tables import (
    row,
    summary_cells,
)
from navfail.experiments.runs import CVRun
from navfail.metrics.evaluation import aggregate, evaluate

#: The paper's two approaches (Tables 1-3): "standard" is class-balanced training,
#: "cost-sensitive" the fixed consequence weighting.
STANDARD, COST_SENSITIVE = "class_balanced", "fixed"
APPROACH = {"standard": STANDARD, "cost_sensitive": COST_SENSITIVE}
CONDITIONS = ("class_balanced", "threshold_moving", "fixed", "dynamic", "adaptive")
CONDITION_NAMES = {"class_balanced": "Class-bal.", "threshold_moving": "Thresh-move",
                   "fixed": "Fixed cons.", "dynamic": "Dyn. only", "adaptive": "Dyn.+adapt.",
                   "all_positive": "trivial: all positive",
                   "all_negative": "trivial: all negative"}


def trivial_rows(t: FeatureTable, folds: list[np.ndarray], metrics: list[str],
                 labels: Callable[[str], dict]) -> list[dict]:
    """Predict-all-positive and predict-all-negative over the same test folds."""
    out = []
    for name, value in (("all_positive", 1.0), ("all_negative", 0.0)):
        per = [evaluate(np.full(len(i), value), t.target[i], t.cost[i], levels=t.levels)
               for i in folds]
        out.append(row(labels(name), summary_cells(aggregate(per), metrics)))
    return out


def fold_test_indices(run: CVRun) -> list[np.ndarray]:
    return [f["test_idx"] for f in run.folds]


def lift_note() -> str:
    return ("`hsr_lift` = HSR - FPR: what a method detects beyond a rule that alerts at "
            "random on the same share of windows (which reaches HSR = FPR, the line between "
            "the two trivial rows). A lift near 0 is no better than trivial.")
