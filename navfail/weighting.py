"""Sample-weighting schemes (paper sections 3.2-3.4), model-agnostic NumPy.

``sample_weights(scheme, cost, context=None, **params)`` returns one weight per
training sample, normalised to unit mean, for any estimator that accepts
``sample_weight``:

- ``none``: all ones;
- ``class_balanced``: ``n / (2 n_class)`` per class (scikit-learn's "balanced");
- ``fixed``: ``w = 1 + lambda c`` (lambda 2.0);
- ``dynamic``: ``w = 1 + lambda C_dyn``, ``C_dyn = c (1 + alpha V + beta U + gamma P)``
  (alpha 0.5, beta 1.0, gamma 1.5);
- ``adaptive``: ``w = 1 + lambda_i C_dyn``, ``lambda_i = lambda_0 (1 + eta U + rho P)``
  (lambda_0 1.5, eta 1.0, rho 2.0).

``context`` is ``(N, 3)`` with columns ``V, U, P`` in [0, 1] (U scaled with
training-fold statistics, see :meth:`navfail.windows.WindowSet.context`).
``coef_scale`` multiplies every context coefficient (the paper's section 5.9
robustness sweep).

>>> import numpy as np
>>> c = np.array([0.0, 1.0, 5.0, 25.0])
>>> w = sample_weights("fixed", c)
>>> np.round(w * (1 + 2.0 * c).mean(), 6).tolist()
[1.0, 3.0, 11.0, 51.0]
>>> float(sample_weights("adaptive", c, np.zeros((4, 3))).mean())
1.0
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, NamedTuple

import numpy as np

from navfail.checks import ConfigError, bounds, check_choice, from_mapping, reject_unknown

SCHEMES = ("none", "class_balanced", "fixed", "dynamic", "adaptive")

_COEF = bounds(0.0)


@dataclass(frozen=True)
class NoParams:
    """``none`` and ``class_balanced`` take no parameters."""


@dataclass(frozen=True)
class FixedParams:
    """``w = 1 + lam c`` (section 3.2)."""

    lam: float = field(default=2.0, metadata=_COEF)


@dataclass(frozen=True)
class _ContextCoefficients:
    """The dynamic consequence's context coefficients, shared by both context schemes:
    ``C_dyn = c (1 + s (alpha V + beta U + gamma P))``, ``s = coef_scale``."""

    alpha: float = field(default=0.5, metadata=_COEF)
    beta: float = field(default=1.0, metadata=_COEF)
    gamma: float = field(default=1.5, metadata=_COEF)
    coef_scale: float = field(default=1.0, metadata=_COEF)


@dataclass(frozen=True)
class DynamicParams(_ContextCoefficients):
    """``w = 1 + lam C_dyn`` (section 3.3)."""

    lam: float = field(default=2.0, metadata=_COEF)


@dataclass(frozen=True)
class AdaptiveParams(_ContextCoefficients):
    """``w = 1 + lam_i C_dyn``, ``lam_i = lam0 (1 + s (eta U + rho P))`` (3.4)."""

    lam0: float = field(default=1.5, metadata=_COEF)
    eta: float = field(default=1.0, metadata=_COEF)
    rho: float = field(default=2.0, metadata=_COEF)


#: Each scheme's parameters, declared with their bounds.
PARAMS: dict[str, type] = {"none": NoParams, "class_balanced": NoParams,
                           "fixed": FixedParams, "dynamic": DynamicParams,
                           "adaptive": AdaptiveParams}
#: Each scheme's default parameters.
DEFAULTS: dict[str, dict[str, float]] = {k: asdict(v()) for k, v in PARAMS.items()}


def scheme_params(scheme: str, params: dict[str, Any] | None = None,
                  prefix: str = "") -> dict[str, float]:
    """``scheme``'s parameters: the given ones checked against their bounds, the others
    at their defaults.

    >>> scheme_params("fixed", {"lam": 1.0})
    {'lam': 1.0}
    """
    check_choice("scheme", scheme, SCHEMES)
    return asdict(from_mapping(PARAMS[scheme], params or {}, prefix))


def sample_weights(scheme: str, cost: np.ndarray, context: np.ndarray | None = None,
                   target: np.ndarray | None = None, **params: Any) -> np.ndarray:
    """Per-sample training weights with unit mean.

    ``target`` (0/1) is needed only by ``class_balanced``; by default it is
    ``cost > 0`` (every positive carries a cost).
    """
    p = scheme_params(scheme, params)
    c = np.asarray(cost, dtype=np.float64)
    if c.ndim != 1:
        raise ConfigError(f"cost: must be one-dimensional, got shape {c.shape}")
    if c.size == 0:
        raise ConfigError("cost: empty, no samples to weight")
    if not np.all(np.isfinite(c)) or np.any(c < 0):
        raise ConfigError("cost: must be finite and >= 0")
    if scheme == "none":
        w = np.ones_like(c)
    elif scheme == "class_balanced":
        y = (c > 0) if target is None else np.asarray(target)
        if y.shape != c.shape:
            raise ConfigError(f"target: shape {y.shape} differs from cost {c.shape}")
        y = y.astype(bool)
        n_pos = int(y.sum())
        n_neg = len(y) - n_pos
        if n_pos == 0 or n_neg == 0:
            raise ConfigError("target: class_balanced needs both classes in the training set")
        w = np.where(y, len(y) / (2.0 * n_pos), len(y) / (2.0 * n_neg))
    elif scheme == "fixed":
        w = 1.0 + p["lam"] * c
    else:
        V, U, P = _context(context, len(c))
        s = p["coef_scale"]
        c_dyn = c * (1.0 + s * (p["alpha"] * V + p["beta"] * U + p["gamma"] * P))
        if scheme == "dynamic":
            w = 1.0 + p["lam"] * c_dyn
        else:
            lam_i = p["lam0"] * (1.0 + s * (p["eta"] * U + p["rho"] * P))
            w = 1.0 + lam_i * c_dyn
    return w / w.mean()


def _context(context: np.ndarray | None, n: int) -> tuple[np.ndarray, ...]:
    if context is None:
        raise ConfigError("context: the dynamic and adaptive schemes need (N, 3) context [V, U, P]")
    ctx = np.asarray(context, dtype=np.float64)
    if ctx.shape != (n, 3):
        raise ConfigError(f"context: must have shape ({n}, 3) for columns V, U, P, "
                         f"got {ctx.shape}")
    if not np.all(np.isfinite(ctx)):
        raise ConfigError("context: contains NaN or infinite values")
    if np.any(ctx < 0) or np.any(ctx > 1):
        raise ConfigError("context: V, U and P must lie in [0, 1]")
    return ctx[:, 0], ctx[:, 1], ctx[:, 2]


class Weighting(NamedTuple):
    """A checked ``weighting`` config group: the scheme and its parameters.

    >>> Weighting.from_dict({"scheme": "fixed", "params": {"lam": 1.0}})
    Weighting(scheme='fixed', params={'lam': 1.0})
    """

    scheme: str
    params: dict[str, float]

    @staticmethod
    def from_dict(cfg: dict[str, Any]) -> Weighting:
        weight_fn_from_config(cfg)  # the scheme and its parameters, checked
        return Weighting(cfg["scheme"], dict(cfg.get("params") or {}))


def weight_fn_from_config(cfg: dict[str, Any]) -> Any:
    """A ``(cost, context, target) -> weights`` function from a ``weighting/`` config.

    >>> fn = weight_fn_from_config({"scheme": "fixed", "params": {"lam": 1.0}})
    >>> fn(np.array([0.0, 1.0]), None, np.array([0, 1])).tolist()
    [0.6666666666666666, 1.3333333333333333]
    """
    cfg = dict(cfg)
    reject_unknown("weighting", cfg, ("scheme", "params"))
    scheme = check_choice("weighting.scheme", cfg.get("scheme"), SCHEMES)
    params = dict(cfg.get("params") or {})
    scheme_params(scheme, params, "weighting.params")  # checked now, before any work
    return SchemeWeights(scheme, tuple(sorted(params.items())))


@dataclass(frozen=True)
class SchemeWeights:
    """``(cost, context, target) -> weights`` of one scheme and its parameters; a plain
    object rather than a closure, so that a data module holding it can be sent to other
    processes (Lightning's spawned DDP pickles it). ``level_costs`` (a cost-ratio sweep):
    the cost the scheme sees for each severity level 0-3, read straight off each
    sample's level (``severity``), not back from its label cost.

    >>> w = SchemeWeights("fixed", (("lam", 1.0),), level_costs=(0.0, 1.0, 2.0, 5.0))
    >>> v = w(np.array([0.0, 25.0]), None, np.array([0, 1]), severity=np.array([0, 3]))
    >>> float(v[1] / v[0])  # 1 + 5 against 1: the level's sweep cost, not the label's 25
    6.0
    """

    scheme: str
    params: tuple[tuple[str, float], ...] = ()
    level_costs: tuple[float, ...] | None = None

    @property
    def reads_severity(self) -> bool:
        """Whether the data module must pass each sample's severity level."""
        return self.level_costs is not None

    def __call__(self, cost: np.ndarray, context: np.ndarray | None,
                 target: np.ndarray, severity: np.ndarray | None = None) -> np.ndarray:
        if self.level_costs is None:
            c = cost
        elif severity is None:
            raise ConfigError("severity: a cost-ratio sweep reads each sample's severity "
                              "level; pass severity=")
        else:
            c = np.asarray(self.level_costs, dtype=np.float64)[np.asarray(severity)]
        return sample_weights(self.scheme, c, context, target, **dict(self.params))
