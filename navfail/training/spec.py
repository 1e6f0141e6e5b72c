"""One cross-validation run, specified once: :class:`RunSpec`.

A run is fixed by its data (the table's content), model and resolved model config,
weighting and its parameters, the fold protocol and its gap, the number of folds,
the validation and calibration shares, the costs the weights see, the decision
threshold and the seed. :meth:`RunSpec.build` resolves every default in one place
(the protocol from the table, the gap from window + horizon, the validation share
from the data for a model that uses validation); ``scripts/train.py``, the
reproduction, the closed loop and the benchmarks all build one, and the run store hashes it whole
(:meth:`RunSpec.key`), so no field can change a result without changing its key.

>>> s = RunSpec(data="uci", model="lr", model_cfg='{"arch": "lr"}', scheme="fixed",
...             params=(("lam", 2.0),), protocol="blocked", gap=15)
>>> s.key("digest") == s.replace(gap=16).key("digest")
False
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from typing import Any

from omegaconf import DictConfig, ListConfig, OmegaConf

from navfail.checks import ConfigError, check_choice, check_int, check_number, check_threshold
from navfail.data.load import DEFAULT_VAL_FRACTION
from navfail.data.splits import PROTOCOLS, FoldIndices, fold_indices
from navfail.data.table import FeatureTable
from navfail.labels import CostLevels
from navfail.models.factory import estimator_factory, is_lightning
from navfail.training import crossval
from navfail.weighting import weight_fn_from_config

#: Bumped when what a key covers changes meaning (3: the whole spec, threshold included).
KEY_VERSION = 3


@dataclass(frozen=True)
class RunSpec:
    """Everything one cross-validation's predictions depend on, except the data's bytes
    (given to :meth:`key` as the table's digest)."""

    data: str
    model: str
    model_cfg: str  # the resolved model config as canonical JSON (hashable, immutable)
    scheme: str
    params: tuple[tuple[str, float], ...] = ()
    protocol: str = "group_kfold"
    gap: int = 15
    n_folds: int = 5
    val_fraction: float = 0.0
    cal_fraction: float = 0.0
    cost_ratio: tuple[float, float, float] | None = None  # costs the weights see
    threshold: float = 0.5
    seed: int = 0

    @classmethod
    def build(cls, *, data: str, table: FeatureTable, model: str,
              model_cfg: Mapping[str, Any], scheme: str,
              params: Mapping[str, float] | None = None, protocol: str | None = None,
              gap: int | None = None, n_folds: int = 5, cal_fraction: float = 0.0,
              cost_ratio: tuple[float, float, float] | None = None,
              threshold: float = 0.5, seed: int = 0) -> RunSpec:
        """A spec with every default resolved and checked: ``protocol`` from the table's
        own, ``gap`` from ``table.info["gap"]`` (window + horizon by default, never
        less), the validation share from the data's ``val_fraction`` for a model that
        uses validation episodes (a Lightning model unless ``use_validation: false``) and
        0 for the others (they train on every training episode, as the paper's LR and
        trees)."""
        protocol = check_choice("protocol", protocol or table.info.get("protocol",
                                                                       "group_kfold"),
                                PROTOCOLS)
        span = int(table.info.get("window", 0)) + int(table.info.get("horizon", 0))
        gap = table.info.get("gap", span) if gap is None else gap
        check_int("gap", gap, low=span)
        cfg = _plain(model_cfg)
        val = (float(table.info.get("val_fraction", DEFAULT_VAL_FRACTION))
               if uses_validation(cfg) else 0.0)
        ratio = None if cost_ratio is None else tuple(float(r) for r in cost_ratio)
        return cls(data=data, model=model, model_cfg=_canonical(cfg),
                   scheme=scheme, params=tuple(sorted((params or {}).items())),
                   protocol=protocol, gap=int(gap),
                   n_folds=check_int("n_folds", n_folds, low=2),
                   val_fraction=val,
                   cal_fraction=check_number("cal_fraction", cal_fraction, 0.0, 1.0,
                                             open_high=True),
                   cost_ratio=ratio,  # type: ignore[arg-type]
                   threshold=check_threshold(threshold),
                   seed=check_int("seed", seed, low=0))

    def replace(self, **changes: Any) -> RunSpec:
        """A copy with ``changes`` (a spec is immutable)."""
        return dataclasses.replace(self, **changes)

    @staticmethod
    def check(cfg: Mapping[str, Any], trainer: dict[str, Any] | None = None
              ) -> Callable[[], Any]:
        """The run settings of a job config (``model``, ``weighting``, ``threshold``,
        ``seed``, ``n_folds``, ``protocol``), checked before any data exists: the
        weighting and its parameters, the numbers, and the model's settings tried on a
        stand-in. Returns the estimator factory those settings make."""
        weighting = _plain(cfg["weighting"])
        weight_fn_from_config(weighting)
        check_int("seed", cfg["seed"], low=0)
        check_int("n_folds", cfg["n_folds"], low=2)
        check_threshold(cfg["threshold"])
        if cfg.get("protocol") is not None:
            check_choice("protocol", cfg["protocol"], PROTOCOLS)
        model_cfg = _plain(cfg["model"])
        return estimator_factory(model_cfg, cfg["seed"], cfg["threshold"], trainer,
                                 scheme=weighting["scheme"])

    @property
    def weighting(self) -> dict[str, Any]:
        """The weighting scheme and its parameters, as a ``weighting`` config block."""
        return {"scheme": self.scheme, "params": dict(self.params)}

    @property
    def model_config(self) -> dict[str, Any]:
        """The resolved model config."""
        return json.loads(self.model_cfg)

    def key(self, data_digest: str) -> str:
        """Hash of the whole spec and the data's content."""
        blob = json.dumps({"spec": asdict(self), "data_sha256": data_digest,
                           "v": KEY_VERSION}, sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()[:20]

    def estimator_factory(self, trainer: dict[str, Any] | None = None
                          ) -> Callable[[], Any]:
        """A factory of fresh estimators for this spec's model (settings checked now)."""
        return estimator_factory(self.model_config, self.seed, self.threshold, trainer,
                                 scheme=self.scheme)

    def fold_indices(self, table: FeatureTable, fold: int) -> FoldIndices:
        """Fit / validation / calibration / test indices of ``fold``."""
        return fold_indices(table, fold, n_folds=self.n_folds, protocol=self.protocol,
                            gap=self.gap, val_fraction=self.val_fraction,
                            cal_fraction=self.cal_fraction, seed=self.seed)

    def run_fold(self, table: FeatureTable, fold: int,
                 make_estimator: Callable[[], Any] | None = None,
                 fit_kwargs: Callable[[Any], dict] | None = None) -> crossval.FoldResult:
        """Train on ``fold``'s fit partition and predict its test (and calibration) set."""
        return crossval.run_fold(self, table, fold, make_estimator or self.estimator_factory(),
                                 sweep_costs(self.cost_ratio, table.levels), fit_kwargs)


def uses_validation(model_cfg: Mapping[str, Any]) -> bool:
    """Whether a model config holds validation episodes out (to keep its best epoch and
    stop early): Lightning models unless ``use_validation`` is false."""
    return is_lightning(dict(model_cfg)) and bool(model_cfg.get("use_validation", True))


def sweep_costs(ratio: tuple[float, float, float] | None, levels: CostLevels
                ) -> tuple[float, float, float, float] | None:
    """The costs the weights see for severity levels 0-3 under a cost-ratio sweep
    (``ratio``), or None where the table's own ``levels`` already give them.

    >>> sweep_costs((1, 2, 5), CostLevels())
    (0.0, 1.0, 2.0, 5.0)
    >>> sweep_costs((1, 5, 25), CostLevels()) is None
    True
    """
    if ratio is None:
        return None
    target = CostLevels(tuple(ratio))
    return None if target == levels else (0.0, *target.costs)


def _plain(model_cfg: Mapping[str, Any]) -> dict[str, Any]:
    """The model config as plain dicts and lists (a Hydra/OmegaConf config, or a dict
    holding parts of one, resolved), so that the spec's JSON holds every setting."""
    def plain(v: Any) -> Any:
        if isinstance(v, (DictConfig, ListConfig)):
            return OmegaConf.to_container(v, resolve=True)
        if isinstance(v, Mapping):
            return {k: plain(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        return v

    return plain(model_cfg)


def _canonical(cfg: dict[str, Any]) -> str:
    """Canonical JSON of a model config; a value JSON cannot hold is refused by name
    (written as its ``str`` it would train on a string and key the store by it)."""
    try:
        return json.dumps(cfg, sort_keys=True)
    except TypeError as e:
        raise ConfigError(f"model: every setting must be a number, string, boolean, null, "
                          f"list or mapping ({e})") from None
