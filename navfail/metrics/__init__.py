"""Safety metrics for consequence-sensitive failure prediction.

Importable on its own (it needs only torch, torchmetrics and NumPy)::

    from navfail.metrics import high_severity_recall, HighSeverityRecall

Functional forms live in :mod:`navfail.metrics.functional`, ``torchmetrics``
classes in :mod:`navfail.metrics.classes`, and the flat metrics dict of one set of
predictions with its fold aggregate in :mod:`navfail.metrics.evaluation` (imported
on its own: it also needs scikit-learn).
"""

from navfail.metrics.classes import (
    CollisionRecall,
    CostDetectionRate,
    CostWeightedF1,
    FalsePositiveRate,
    HighSeverityRecall,
    MissedCost,
)
from navfail.metrics.functional import (
    collision_recall,
    cost_detection_rate,
    cost_weighted_f1,
    false_positive_rate,
    high_severity_recall,
    missed_cost,
)

__all__ = [
    "CollisionRecall",
    "CostDetectionRate",
    "CostWeightedF1",
    "FalsePositiveRate",
    "HighSeverityRecall",
    "MissedCost",
    "collision_recall",
    "cost_detection_rate",
    "cost_weighted_f1",
    "false_positive_rate",
    "high_severity_recall",
    "missed_cost",
]
