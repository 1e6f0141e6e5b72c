"""The continuous safety frontier: a method against the class-balanced model at exactly
the method's false-positive rate.

A weighting that raises recall also raises the false-alarm rate, and the class-balanced
model reaches any false-alarm rate by moving its threshold. So a gain is judged where
the rates match: fold by fold, the method keeps its own operating point (threshold 0.5),
its false-positive rate on the calibration episodes becomes the target, and the
class-balanced model's threshold is the one reaching that target on the same calibration
episodes, frozen, then both are scored on the same test episodes. The paired episode
bootstrap (:func:`navfail.metrics.functional.paired_episode_bootstrap`) gives the recall
difference and its interval. No grid is read and nothing is interpolated.

:func:`frontier_kind` is the rule: a *ranking gain* when the interval lies above zero
(the class-balanced model at the same rate is worse), otherwise an *operating-point
effect* (it is not worse, within the interval).

Where no calibration episodes exist (``calibrated=False``), the target is the method's
rate on the test fold and the class-balanced threshold is read off the test fold's ROC
curve: a comparison of rankings at one rate, not a deployable operating point.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from navfail.calibration import threshold_for_fpr
from navfail.data.table import FeatureTable
from navfail.metrics.functional import episode_sums, paired_episode_bootstrap
from navfail.training.runs import CVRun
from study.analyses.tables import cell, row, table

RANKING_GAIN = "ranking gain"
OPERATING_POINT = "operating-point effect"


def fpr_at(proba: np.ndarray, y: np.ndarray, threshold: float) -> float:
    """The false-positive rate of alerting at ``proba >= threshold`` on these samples."""
    neg = y == 0
    return float((proba[neg] >= threshold).mean()) if neg.any() else float("nan")


def at_method_fpr(t: FeatureTable, method: CVRun, reference: CVRun, *, n_boot: int,
                  seed: int, calibrated: bool = True, threshold: float = 0.5,
                  severity: str = "high_severity") -> dict[str, Any]:
    """``method`` at ``threshold`` against ``reference`` at the method's false-positive
    rate, both on the same test episodes (see the module docstring). Recall counts the
    positives of ``severity`` and above (``high_severity`` or ``collision``). Returns the
    mean target rate, each side's pooled recall and FPR on the test folds, the paired
    differences (method - reference) with 95 % intervals, and :func:`frontier_kind`."""
    if severity not in ("high_severity", "collision"):
        raise ValueError(f"severity: {severity!r}; allowed: 'high_severity', 'collision'")
    min_cost = float(getattr(t.levels, severity))
    hard: dict[str, list[np.ndarray]] = {"method": [], "reference": []}
    targets, idx = [], []
    for fm, fr in zip(method.folds, reference.folds, strict=True):
        ti = fm["test_idx"]
        if not np.array_equal(ti, fr["test_idx"]):
            raise ValueError("method and reference: their folds hold different test "
                             "episodes; compare runs with the same folds")
        if calibrated:
            ci = fm["cal_idx"]
            if not np.array_equal(ci, fr["cal_idx"]):
                raise ValueError("method and reference: different calibration episodes")
            tgt = fpr_at(fm["cal_proba"], t.target[ci], threshold)
            thr = threshold_for_fpr(fr["cal_proba"], t.target[ci], tgt)
        else:
            tgt = fpr_at(fm["proba"], t.target[ti], threshold)
            thr = threshold_for_fpr(fr["proba"], t.target[ti], tgt)
        targets.append(tgt)
        idx.append(ti)
        hard["method"].append(fm["proba"] >= threshold)
        hard["reference"].append(fr["proba"] >= thr)
    ti = np.concatenate(idx)
    y, c, g = t.target[ti].astype(np.int64), t.cost[ti].astype(np.float64), t.group[ti]
    sums = {k: episode_sums(np.concatenate(v), y, c, g, min_cost=min_cost)
            for k, v in hard.items()}
    d = paired_episode_bootstrap(sums["reference"], sums["method"], n_boot=n_boot, seed=seed)
    out: dict[str, Any] = {"target_fpr": float(np.mean(targets)), "calibrated": calibrated,
                           "severity": severity}
    for k, s in sums.items():
        out[k] = {"recall": float(s["detected"].sum() / s["high"].sum()),
                  "fpr": float(s["fp"].sum() / s["negatives"].sum())}
    out["d_recall"], out["d_fpr"] = d["hsr"], d["fpr"]
    out["kind"] = frontier_kind(out)
    return out


def frontier_kind(cmp: dict[str, Any]) -> str:
    """The rule: a *ranking gain* if the recall difference's 95 % interval lies above 0,
    else an *operating-point effect*.

    >>> frontier_kind({"d_recall": {"diff": 0.02, "lo": 0.01, "hi": 0.03}})
    'ranking gain'
    >>> frontier_kind({"d_recall": {"diff": 0.01, "lo": -0.01, "hi": 0.03}})
    'operating-point effect'
    """
    return RANKING_GAIN if cmp["d_recall"]["lo"] > 0 else OPERATING_POINT


def describe(cmp: dict[str, Any], name: str, reference: str = "class-balanced") -> str:
    """One evidence sentence for a comparison of :func:`at_method_fpr`."""
    what = "collision recall" if cmp["severity"] == "collision" else "HSR"
    d = cmp["d_recall"]
    how = ("on calibration episodes" if cmp["calibrated"]
           else "read off the test folds' ROC curves")
    return (f"{reference} at {name}'s FPR ({cmp['target_fpr']:.3f}, threshold chosen {how}): "
            f"{what} {cmp['reference']['recall']:.3f} at test FPR "
            f"{cmp['reference']['fpr']:.3f} vs {name} {cmp['method']['recall']:.3f} at "
            f"{cmp['method']['fpr']:.3f}, difference {d['diff']:+.3f} (paired 95 % CI "
            f"{d['lo']:+.3f} to {d['hi']:+.3f}): {cmp['kind']}")


#: The metric columns of :func:`frontier_table`.
COLUMNS = ["target_fpr", "reference_recall", "reference_fpr", "method_recall", "method_fpr",
           "d_recall", "ci95_lo", "ci95_hi"]


def frontier_table(title: str, labels: list[str], items: list[tuple[dict, dict]],
                   note: str = "") -> dict[str, Any]:
    """A report table of comparisons: ``items`` are ``(labels, at_method_fpr result)``."""
    rows = []
    for lab, cmp in items:
        d = cmp["d_recall"]
        rows.append(row({**lab, "kind": cmp["kind"]}, {
            "target_fpr": cell(cmp["target_fpr"]),
            "reference_recall": cell(cmp["reference"]["recall"]),
            "reference_fpr": cell(cmp["reference"]["fpr"]),
            "method_recall": cell(cmp["method"]["recall"]),
            "method_fpr": cell(cmp["method"]["fpr"]),
            "d_recall": cell(d["diff"]), "ci95_lo": cell(d["lo"]), "ci95_hi": cell(d["hi"])}))
    return table(title, [*labels, "kind"], COLUMNS, rows,
                 (note + " " + RULE_TEXT).strip())


#: The rule of :func:`frontier_kind`, as the report prints it.
RULE_TEXT = ("Each method keeps its own operating point (threshold 0.5); target_fpr is its "
             "false-positive rate on each fold's calibration episodes (mean over folds), and "
             "the class-balanced model of the same architecture gets the threshold reaching "
             "that rate on the same calibration episodes; both are then scored once on the "
             "same test episodes (recall and FPR pooled over the folds). d_recall = method - "
             "class-balanced, with a paired 95 % bootstrap interval over test episodes. A "
             "*ranking gain* if the interval lies above 0; otherwise an *operating-point "
             "effect*: the class-balanced model reaches the same recall at the same rate by "
             "moving its threshold.")
