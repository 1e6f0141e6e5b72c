"""Safety metrics, functional form (paper section 4.2).

Every function takes ``(preds, target, cost, *, threshold=0.5, ...)``:
``preds`` are probabilities (floats in [0, 1], thresholded at ``>= threshold``)
or hard 0/1 predictions (integer or bool); ``target`` is 0/1; ``cost`` is the
consequence cost of each sample (0 for negatives, > 0 for positives). Torch
tensors and NumPy arrays are both accepted; results are 0-d float64 tensors.

Inputs are checked (shapes, probabilities in [0, 1], 0/1 targets, costs >= 0 and > 0
exactly on positives) unless ``validate_args=False``, as in torchmetrics: a sweep
checks its inputs once (:mod:`navfail.metrics.sweeps`) and then skips the checks at
every threshold.

An empty subset gives NaN, never 0: high-severity recall with no sample of cost
>= 5, collision recall with no collision, CDR with no positive cost, FPR with no
negative, CW-F1 with nothing to score. NaN means "undefined on this data";
averaging over folds should skip it (``numpy.nanmean``) and say so.

>>> import numpy as np
>>> p = np.array([0.9, 0.2, 0.7, 0.1, 0.6])
>>> y = np.array([1, 1, 1, 0, 0])
>>> c = np.array([25.0, 5.0, 1.0, 0.0, 0.0])
>>> float(high_severity_recall(p, y, c))   # caught the collision, missed the near-miss
0.5
>>> float(missed_cost(p, y, c))
5.0
>>> round(float(cost_detection_rate(p, y, c)), 4)   # 1 - 5 / 31
0.8387
>>> float(collision_recall(p, y, c))
1.0
>>> float(false_positive_rate(p, y, c))
0.5
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from torch import Tensor

from navfail.checks import ConfigError, check_number, check_threshold
from navfail.labels import CostLevels

ArrayLike = Tensor | np.ndarray

#: The paper's cost levels' "high severity" (near-miss and worse) and collision costs:
#: the defaults for a user's own costs; navfail's tables carry their own
#: (:class:`navfail.labels.CostLevels`).
HIGH_SEVERITY_COST = CostLevels().high_severity
COLLISION_COST = CostLevels().collision


def _as_tensor(x: Any, name: str) -> Tensor:
    if isinstance(x, Tensor):
        return x.detach()
    if isinstance(x, np.ndarray | list | tuple) or np.isscalar(x):
        a = np.asarray(x)
        if a.dtype.kind not in "biuf":
            raise ConfigError(f"{name}: must be numeric (bool, int or float), got dtype {a.dtype}")
        return torch.from_numpy(np.ascontiguousarray(a))
    raise ConfigError(f"{name}: expected a torch tensor or NumPy array, got {type(x).__name__}")


def check_min_cost(min_cost: float, name: str = "min_cost") -> float:
    return check_number(name, min_cost, 0.0, open_low=True)


def _inputs(preds: ArrayLike, target: ArrayLike, cost: ArrayLike, threshold: float,
            validate_args: bool = True) -> tuple[Tensor, Tensor, Tensor]:
    """(hard predictions, target, cost) as bool, bool, float64; checked unless
    ``validate_args`` is False (then the inputs must already be valid)."""
    if not validate_args:
        p = torch.as_tensor(preds).reshape(-1)
        c = torch.as_tensor(cost).reshape(-1).to(torch.float64)
        y = torch.as_tensor(target).reshape(-1).to(device=c.device, dtype=torch.bool)
        hard = p >= threshold if p.is_floating_point() else p.to(torch.bool)
        return hard.to(c.device), y, c
    threshold = check_threshold(threshold)
    p = _as_tensor(preds, "preds").reshape(-1)
    y = _as_tensor(target, "target").reshape(-1)
    c = _as_tensor(cost, "cost").reshape(-1).to(torch.float64)
    y = y.to(c.device) if y.device != c.device else y
    if not (p.shape == y.shape == c.shape):
        raise ConfigError(f"preds, target, cost: shapes differ ({tuple(p.shape)}, "
                         f"{tuple(y.shape)}, {tuple(c.shape)})")
    if p.is_floating_point():
        if torch.isnan(p).any():
            raise ConfigError("preds: contains NaN")
        if p.numel() and (p.min() < 0 or p.max() > 1):
            raise ConfigError("preds: probabilities must lie in [0, 1] (or pass 0/1 labels)")
        hard = p >= threshold
    else:
        if p.numel() and not torch.isin(p.to(torch.int64),
                                        torch.tensor([0, 1], device=p.device)).all():
            raise ConfigError("preds: integer predictions must be 0 or 1")
        hard = p.to(torch.bool)
    if y.is_floating_point() and y.numel() and not torch.isin(y, torch.tensor(
            [0.0, 1.0], dtype=y.dtype, device=y.device)).all():
        raise ConfigError("target: must be 0 or 1")
    if not y.is_floating_point() and y.numel() and not torch.isin(
            y.to(torch.int64), torch.tensor([0, 1], device=y.device)).all():
        raise ConfigError("target: must be 0 or 1")
    y = y.to(torch.bool)
    if not torch.isfinite(c).all():
        raise ConfigError("cost: contains NaN or infinite values")
    if (c < 0).any():
        raise ConfigError("cost: must be >= 0")
    if (y & (c <= 0)).any():
        raise ConfigError("cost: every positive (target 1) needs a cost > 0")
    if (~y & (c != 0)).any():
        raise ConfigError("cost: negatives (target 0) must have cost 0")
    return hard.to(p.device), y, c


# ---------------------------------------------------------------- statistics
# Each metric is a ratio of sums; ``*_update`` returns the sums (what the
# torchmetrics classes accumulate), ``*_compute`` turns them into the metric.

def _div(num: Tensor, den: Tensor) -> Tensor:
    num = num.to(torch.float64)
    den = den.to(torch.float64)
    return torch.where(den > 0, num / torch.clamp(den, min=1e-300),
                       torch.tensor(float("nan"), dtype=torch.float64, device=den.device))


def recall_at_cost_update(preds: ArrayLike, target: ArrayLike, cost: ArrayLike, *,
                          threshold: float = 0.5, min_cost: float,
                          validate_args: bool = True) -> tuple[Tensor, Tensor]:
    """(detected, total) over positives with cost >= ``min_cost``."""
    if validate_args:
        min_cost = check_min_cost(min_cost)
    p, y, c = _inputs(preds, target, cost, threshold, validate_args)
    sel = y & (c >= min_cost)
    return (p & sel).sum().to(torch.float64), sel.sum().to(torch.float64)


def recall_compute(detected: Tensor, total: Tensor) -> Tensor:
    return _div(detected, total)


def cost_update(preds: ArrayLike, target: ArrayLike, cost: ArrayLike, *,
                threshold: float = 0.5, min_cost: float = 0.0,
                validate_args: bool = True) -> tuple[Tensor, Tensor]:
    """(missed cost, total positive cost), over positives with cost >= ``min_cost``."""
    p, y, c = _inputs(preds, target, cost, threshold, validate_args)
    if min_cost > 0:
        y = y & (c >= min_cost)
    return (c * (y & ~p)).sum(), (c * y).sum()


def cdr_compute(missed: Tensor, total: Tensor) -> Tensor:
    return 1.0 - _div(missed, total)


def cw_f1_update(preds: ArrayLike, target: ArrayLike, cost: ArrayLike, *,
                 threshold: float = 0.5,
                 validate_args: bool = True) -> tuple[Tensor, Tensor, Tensor]:
    """Weighted (tp, fp, fn): tp and fn weighted by 1 + c, fp by 1."""
    p, y, c = _inputs(preds, target, cost, threshold, validate_args)
    w = 1.0 + c
    return (w * (p & y)).sum(), (p & ~y).sum().to(torch.float64), (w * (~p & y)).sum()


def cw_f1_compute(tp: Tensor, fp: Tensor, fn: Tensor) -> Tensor:
    return _div(2.0 * tp, 2.0 * tp + fp + fn)


def fpr_update(preds: ArrayLike, target: ArrayLike, cost: ArrayLike | None = None, *,
               threshold: float = 0.5, validate_args: bool = True) -> tuple[Tensor, Tensor]:
    """(false positives, negatives); the rate reads no cost (``cost`` may be omitted)."""
    if cost is None:  # a placeholder the input checks accept: 1 for each positive
        cost = _as_tensor(target, "target").reshape(-1).to(torch.float64)
    p, y, _ = _inputs(preds, target, cost, threshold, validate_args)
    return (p & ~y).sum().to(torch.float64), (~y).sum().to(torch.float64)


# ---------------------------------------------------------------- the metrics

def fpr_compute(fp: Tensor, negatives: Tensor) -> Tensor:
    return _div(fp, negatives)


def high_severity_recall(preds: ArrayLike, target: ArrayLike, cost: ArrayLike, *,
                         threshold: float = 0.5, min_cost: float = HIGH_SEVERITY_COST,
                         validate_args: bool = True) -> Tensor:
    """Recall over samples with cost >= ``min_cost`` (near-miss and collision by default).

    >>> float(high_severity_recall([1, 0, 1], [1, 1, 1], [5.0, 25.0, 1.0]))
    0.5
    """
    return recall_compute(*recall_at_cost_update(preds, target, cost, threshold=threshold,
                                                 min_cost=min_cost,
                                                 validate_args=validate_args))


def collision_recall(preds: ArrayLike, target: ArrayLike, cost: ArrayLike, *,
                     threshold: float = 0.5, min_cost: float = COLLISION_COST,
                     validate_args: bool = True) -> Tensor:
    """Recall over collision samples (cost >= 25 by default); NaN if there are none.

    >>> float(collision_recall([1, 0], [1, 1], [25.0, 5.0]))
    1.0
    >>> collision_recall([1, 0], [1, 1], [5.0, 5.0]).isnan().item()
    True
    """
    return high_severity_recall(preds, target, cost, threshold=threshold, min_cost=min_cost,
                                validate_args=validate_args)


def missed_cost(preds: ArrayLike, target: ArrayLike, cost: ArrayLike, *,
                threshold: float = 0.5, min_cost: float = 0.0,
                validate_args: bool = True) -> Tensor:
    """Sum of the costs of the missed positives (false negatives); with ``min_cost``, of
    those with cost >= ``min_cost`` only (``COLLISION_COST``: the missed collision cost).

    >>> float(missed_cost([0.2, 0.8, 0.4], [1, 1, 0], [5.0, 1.0, 0.0]))
    5.0
    >>> float(missed_cost([0.2, 0.1], [1, 1], [25.0, 5.0], min_cost=COLLISION_COST))
    25.0
    """
    return cost_update(preds, target, cost, threshold=threshold, min_cost=min_cost,
                       validate_args=validate_args)[0]


def cost_detection_rate(preds: ArrayLike, target: ArrayLike, cost: ArrayLike, *,
                        threshold: float = 0.5, validate_args: bool = True) -> Tensor:
    """1 - missed cost / total positive cost.

    >>> float(cost_detection_rate([0, 1], [1, 1], [1.0, 3.0]))
    0.75
    """
    return cdr_compute(*cost_update(preds, target, cost, threshold=threshold,
                                    validate_args=validate_args))


def cost_weighted_f1(preds: ArrayLike, target: ArrayLike, cost: ArrayLike, *,
                     threshold: float = 0.5, validate_args: bool = True) -> Tensor:
    """F1 with true positives and false negatives weighted by 1 + c, false positives by 1.

    >>> # tp weight 6, fn weight 2, fp 1: 12 / (12 + 1 + 2)
    >>> float(cost_weighted_f1([1, 0, 1], [1, 1, 0], [5.0, 1.0, 0.0]))
    0.8
    """
    return cw_f1_compute(*cw_f1_update(preds, target, cost, threshold=threshold,
                                       validate_args=validate_args))


def false_positive_rate(preds: ArrayLike, target: ArrayLike, cost: ArrayLike | None = None,
                        *, threshold: float = 0.5, validate_args: bool = True) -> Tensor:
    """False positives / negatives; NaN if there are no negatives. ``cost`` is accepted
    for the uniform ``(preds, target, cost)`` signature and not read.

    >>> float(false_positive_rate([1, 0, 0, 1], [0, 0, 0, 1], [0, 0, 0, 5.0]))
    0.3333333333333333
    >>> float(false_positive_rate([1, 0, 0, 1], [0, 0, 0, 1]))
    0.3333333333333333
    """
    return fpr_compute(*fpr_update(preds, target, cost, threshold=threshold,
                                   validate_args=validate_args))


def episode_sums(preds: ArrayLike, target: ArrayLike, cost: ArrayLike, episode: ArrayLike,
                 *, threshold: float = 0.5, min_cost: float = HIGH_SEVERITY_COST,
                 validate_args: bool = True) -> dict[str, np.ndarray]:
    """The sums behind HSR, FPR and missed cost, per episode (``episode`` ids, in
    ``np.unique`` order): ``detected`` / ``high`` (positives with cost >= ``min_cost``),
    ``fp`` / ``negatives`` and ``missed_cost``. Summed over any multiset of episodes
    they give that resample's metrics (an episode bootstrap).

    >>> s = episode_sums([0.9, 0.1, 0.8, 0.2], [1, 1, 0, 0], [5.0, 25.0, 0, 0], [0, 0, 1, 1])
    >>> s["detected"].tolist(), s["high"].tolist(), s["fp"].tolist(), s["missed_cost"].tolist()
    ([1.0, 0.0], [2.0, 0.0], [0.0, 1.0], [25.0, 0.0])
    """
    p, y, c = _inputs(preds, target, cost, threshold, validate_args)
    if validate_args:
        min_cost = check_min_cost(min_cost)
    _, inv = np.unique(np.asarray(episode).reshape(-1), return_inverse=True)
    if len(inv) != len(y):
        raise ConfigError(f"episode: length {len(inv)} differs from target {len(y)}")
    n = int(inv.max()) + 1 if len(inv) else 0
    hard, pos = p.cpu().numpy(), y.cpu().numpy()
    cc = c.cpu().numpy()
    high = pos & (cc >= min_cost)

    def per(w: np.ndarray) -> np.ndarray:
        return np.bincount(inv, weights=w.astype(np.float64), minlength=n)

    return {"detected": per(high & hard), "high": per(high), "fp": per(~pos & hard),
            "negatives": per(~pos), "missed_cost": per(cc * (pos & ~hard))}


def paired_episode_bootstrap(a: dict[str, np.ndarray], b: dict[str, np.ndarray], *,
                             n_boot: int = 2000, seed: int = 0
                             ) -> dict[str, dict[str, float]]:
    """``b - a`` for HSR, FPR and missed cost (a total) with 95 % percentile intervals,
    from two :func:`episode_sums` of the same episodes: each resample draws episodes
    with replacement and moves both methods' windows of an episode together (a paired
    episode bootstrap).

    >>> y, c, g = [1, 1, 0, 0], [5.0, 5.0, 0, 0], [0, 1, 2, 3]
    >>> a = episode_sums([0.9, 0.1, 0.1, 0.1], y, c, g)
    >>> b = episode_sums([0.9, 0.9, 0.1, 0.1], y, c, g)
    >>> d = paired_episode_bootstrap(a, b, n_boot=200)
    >>> d["hsr"]["diff"], d["missed_cost"]["diff"], d["hsr"]["lo"] >= 0.0
    (0.5, -5.0, True)
    """
    if len(a["high"]) != len(b["high"]):
        raise ConfigError(f"episode sums: {len(a['high'])} and {len(b['high'])} episodes; "
                          "a paired bootstrap needs the same episodes on both sides")
    n = len(a["high"])
    counts = np.random.default_rng(seed).multinomial(n, np.full(n, 1 / n), size=int(n_boot))
    out = {}
    with np.errstate(invalid="ignore", divide="ignore"):
        for name, num, den in (("hsr", "detected", "high"), ("fpr", "fp", "negatives")):
            d = counts @ b[num] / (counts @ b[den]) - counts @ a[num] / (counts @ a[den])
            point = b[num].sum() / b[den].sum() - a[num].sum() / a[den].sum()
            out[name] = {"diff": float(point), "lo": float(np.nanpercentile(d, 2.5)),
                         "hi": float(np.nanpercentile(d, 97.5))}
    d = counts @ (b["missed_cost"] - a["missed_cost"])
    out["missed_cost"] = {"diff": float((b["missed_cost"] - a["missed_cost"]).sum()),
                          "lo": float(np.percentile(d, 2.5)),
                          "hi": float(np.percentile(d, 97.5))}
    return out
