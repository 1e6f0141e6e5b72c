"""Safety metrics as ``torchmetrics.Metric`` classes with summed states.

Each class accumulates the sums its functional twin computes in
:mod:`navfail.metrics.functional` (``dist_reduce_fx="sum"``), so it works under
distributed training and over many ``update`` calls; no metric logic lives here.

>>> import torch
>>> m = HighSeverityRecall()
>>> m.update(torch.tensor([0.9, 0.1]), torch.tensor([1, 1]), torch.tensor([5.0, 25.0]))
>>> m.update(torch.tensor([0.8]), torch.tensor([1]), torch.tensor([1.0]))
>>> float(m.compute())
0.5
"""

from __future__ import annotations

from typing import Any

import torch
from torch import Tensor
from torchmetrics import Metric
from torchmetrics.classification import BinaryAUROC
from torchmetrics.utilities import dim_zero_cat

from navfail.metrics import functional


class _SafetyMetric(Metric):
    is_differentiable = False
    full_state_update = False
    higher_is_better: bool | None = True
    _states: tuple[str, ...] = ()

    def __init__(self, threshold: float = 0.5, validate_args: bool = True,
                 **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.threshold = functional.check_threshold(threshold)
        self.validate_args = bool(validate_args)
        for s in self._states:
            self.add_state(s, default=torch.tensor(0.0, dtype=torch.float64),
                           dist_reduce_fx="sum")

    def _add(self, *values: Tensor) -> None:
        for s, v in zip(self._states, values, strict=True):
            setattr(self, s, getattr(self, s) + v.to(getattr(self, s).device))


class HighSeverityRecall(_SafetyMetric):
    """Recall over samples with cost >= ``min_cost`` (default 5: near-miss and collision).

    >>> m = HighSeverityRecall(threshold=0.3)
    >>> m.update(torch.tensor([0.4]), torch.tensor([1]), torch.tensor([5.0]))
    >>> float(m.compute())
    1.0
    """

    _states = ("detected", "total")

    def __init__(self, threshold: float = 0.5, min_cost: float = functional.HIGH_SEVERITY_COST,
                 validate_args: bool = True, **kwargs: Any) -> None:
        super().__init__(threshold, validate_args, **kwargs)
        self.min_cost = functional.check_min_cost(min_cost)

    def update(self, preds: Tensor, target: Tensor, cost: Tensor) -> None:
        self._add(*functional.recall_at_cost_update(preds, target, cost, threshold=self.threshold,
                                           min_cost=self.min_cost,
                                           validate_args=self.validate_args))

    def compute(self) -> Tensor:
        return functional.recall_compute(self.detected, self.total)


class CollisionRecall(HighSeverityRecall):
    """Recall over collision samples (cost >= 25 by default); NaN if none were seen.

    >>> m = CollisionRecall()
    >>> m.update(torch.tensor([0.9, 0.1]), torch.tensor([1, 1]), torch.tensor([25.0, 25.0]))
    >>> float(m.compute())
    0.5
    """

    def __init__(self, threshold: float = 0.5, min_cost: float = functional.COLLISION_COST,
                 validate_args: bool = True, **kwargs: Any) -> None:
        super().__init__(threshold, min_cost, validate_args, **kwargs)


class CostDetectionRate(_SafetyMetric):
    """1 - missed cost / total positive cost.

    >>> m = CostDetectionRate()
    >>> m.update(torch.tensor([1, 0]), torch.tensor([1, 1]), torch.tensor([3.0, 1.0]))
    >>> float(m.compute())
    0.75
    """

    _states = ("missed", "total")

    def update(self, preds: Tensor, target: Tensor, cost: Tensor) -> None:
        self._add(*functional.cost_update(preds, target, cost, threshold=self.threshold,
                             validate_args=self.validate_args))

    def compute(self) -> Tensor:
        return functional.cdr_compute(self.missed, self.total)


class MissedCost(CostDetectionRate):
    """Sum of the costs of missed positives (lower is better); same sums as CDR.

    >>> m = MissedCost()
    >>> m.update(torch.tensor([0, 1]), torch.tensor([1, 1]), torch.tensor([5.0, 1.0]))
    >>> float(m.compute())
    5.0
    """

    higher_is_better = False

    def compute(self) -> Tensor:
        return self.missed.clone()


class CostWeightedF1(_SafetyMetric):
    """F1 with tp and fn weighted by 1 + c and fp by 1.

    >>> m = CostWeightedF1()
    >>> m.update(torch.tensor([1, 0, 1]), torch.tensor([1, 1, 0]), torch.tensor([5.0, 1.0, 0.0]))
    >>> float(m.compute())
    0.8
    """

    _states = ("tp", "fp", "fn")

    def update(self, preds: Tensor, target: Tensor, cost: Tensor) -> None:
        self._add(*functional.cw_f1_update(preds, target, cost, threshold=self.threshold,
                              validate_args=self.validate_args))

    def compute(self) -> Tensor:
        return functional.cw_f1_compute(self.tp, self.fp, self.fn)


class FalsePositiveRate(_SafetyMetric):
    """False positives / negatives (lower is better).

    >>> m = FalsePositiveRate()
    >>> m.update(torch.tensor([1, 0]), torch.tensor([0, 0]), torch.tensor([0.0, 0.0]))
    >>> float(m.compute())
    0.5
    """

    higher_is_better = False
    _states = ("fp", "negatives")

    def update(self, preds: Tensor, target: Tensor, cost: Tensor | None = None) -> None:
        self._add(*functional.fpr_update(preds, target, cost, threshold=self.threshold,
                            validate_args=self.validate_args))

    def compute(self) -> Tensor:
        return functional.fpr_compute(self.fp, self.negatives)


class AUROC(BinaryAUROC):
    """torchmetrics' exact binary AUROC, NaN (undefined) where the samples hold one class
    only: torchmetrics warns there and scores the missing class's rate as 0, a number
    that means nothing.

    >>> m = AUROC()
    >>> m.update(torch.tensor([0.9, 0.2]), torch.tensor([0, 0]))
    >>> m.compute().isnan().item()
    True
    >>> m.update(torch.tensor([0.8]), torch.tensor([1]))
    >>> float(m.compute())
    0.5
    """

    def compute(self) -> Tensor:
        target = dim_zero_cat(self.target)
        if target.numel() == 0 or bool((target == target[0]).all()):
            return torch.tensor(float("nan"))
        return super().compute()
