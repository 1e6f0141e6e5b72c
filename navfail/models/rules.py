"""Hand rules as models: the baseline every learned monitor must beat.

``model=rule_clearance`` (alert while the clearance is below ``distance_m``),
``model=rule_clearance_window`` (while the window's smallest clearance is),
``model=rule_ttc`` (while the time to collision is below ``ttc_s``, in the spirit of
Nav2's Collision Monitor), ``model=rule_deviation`` (while the path deviation is above
``deviation_m``) and ``model=rule_any`` (any of them). A rule has nothing to fit: its
score is :class:`~navfail.models.networks.RuleNet`'s, monotone in the rule's quantity
and 0.5 exactly at its limit. So a rule gets everything a learned model gets through
the same code: AUROC and a frontier, thresholds chosen on calibration episodes (which
move the limit), conformal risk control, a checkpoint that exports to every monitor
format, replay and the closed loop.

>>> import numpy as np
>>> from navfail.features import FEATURE_NAMES
>>> X = np.zeros((2, len(FEATURE_NAMES)))
>>> X[:, FEATURE_NAMES.index("min_range_current")] = [2.0, 0.5]
>>> RuleEstimator("clearance", distance_m=0.8).fit(X, np.array([0, 1])).predict(X).tolist()
[0, 1]
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch
from sklearn.base import BaseEstimator, ClassifierMixin

from navfail.checks import ConfigError, check_choice
from navfail.features import FEATURE_NAMES
from navfail.files import atomic_write_bytes
from navfail.models.base import NavfailClassifier
from navfail.models.networks import RULES, RuleNet

#: Which feature each rule reads, by name, first match: the clearance at the window's
#: last step (simulated data and episode logs; the UCI ring's smallest reading), its
#: trend over the window (m/s) and the path deviation.
CLEARANCE_FEATURES = ("min_range_current", "ring_min")
WINDOW_CLEARANCE_FEATURES = ("min_range_min",)
TREND_FEATURES = ("min_range_trend",)
DEVIATION_FEATURES = ("path_deviation",)


def _column(names: Sequence[str], wanted: tuple[str, ...], rule: str, what: str) -> int:
    for n in wanted:
        if n in names:
            return list(names).index(n)
    raise ConfigError(f"model.rule: {rule!r} reads the {what} (feature "
                      f"{' or '.join(repr(w) for w in wanted)}), which this data's features "
                      f"({', '.join(names)}) do not hold; choose another rule")


class RuleEstimator(NavfailClassifier, ClassifierMixin, BaseEstimator):
    """A hand rule behind scikit-learn's ``fit`` / ``predict_proba``.

    ``fit`` fits nothing: it finds the rule's features by name (``feature_names``, by
    default the 21 of :data:`~navfail.features.FEATURE_NAMES`) and records the scaler
    of the standardised features it is given (``feature_mean`` / ``feature_std``; none:
    the features are in their own units). Labels and weights are not used. With
    ``checkpoint_dir`` it writes ``best.ckpt`` there, in the format of a Lightning
    model's, so ``scripts/export.py`` exports it.
    """

    input_kind = "features"
    #: :func:`navfail.training.crossval.run_fold` passes the feature names and scaler
    reads_feature_scaler = True
    #: scikit-learn's checks that fit on unnamed columns of any width: a rule reads its
    #: quantities by name, so they cannot apply (the checks of bad input all pass)
    expected_failed_checks: ClassVar[dict[str, str]] = dict.fromkeys((
        "check_classifier_data_not_an_array",
        "check_classifiers_classes",
        "check_classifiers_one_label_sample_weights",
        "check_classifiers_train",
        "check_decision_proba_consistency",
        "check_dict_unchanged",
        "check_dont_overwrite_parameters",
        "check_dtype_object",
        "check_estimators_dtypes",
        "check_estimators_fit_returns_self",
        "check_estimators_nan_inf",
        "check_estimators_overwrite_params",
        "check_estimators_pickle",
        "check_f_contiguous_array_estimator",
        "check_fit2d_1feature",
        "check_fit2d_predict1d",
        "check_fit_check_is_fitted",
        "check_fit_idempotent",
        "check_fit_score_takes_y",
        "check_methods_sample_order_invariance",
        "check_methods_subset_invariance",
        "check_n_features_in",
        "check_n_features_in_after_fitting",
        "check_pipeline_consistency",
        "check_positive_only_tag_during_fit",
        "check_readonly_memmap_input",
        "check_sample_weight_equivalence_on_dense_data",
        "check_sample_weights_list",
        "check_sample_weights_not_an_array",
        "check_sample_weights_not_overwritten",
        "check_sample_weights_shape",
        "check_supervised_y_2d",
    ), "a hand rule reads named feature columns (the clearance, its trend, the path "
       "deviation: the 21 of navfail.features, or feature_names); the check fits unnamed "
       "columns of another width, which the rule refuses by name")

    def __init__(self, rule: str = "clearance", arch: str = "rule", distance_m: float = 0.8,
                 ttc_s: float = 2.0, deviation_m: float = 1.5, contact_m: float = 0.2,
                 ttc_cap_s: float = 10.0, scale_m: float = 0.5, scale_s: float = 1.0,
                 seed: int = 0, threshold: float = 0.5) -> None:
        self.rule = rule
        self.arch = arch
        self.distance_m = distance_m
        self.ttc_s = ttc_s
        self.deviation_m = deviation_m
        self.contact_m = contact_m
        self.ttc_cap_s = ttc_cap_s
        self.scale_m = scale_m
        self.scale_s = scale_s
        self.seed = seed
        self.threshold = threshold

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        tags.target_tags.required = False  # labels are checked when given, never read
        return tags

    def _limits(self) -> dict[str, float]:
        return {"distance_m": self.distance_m, "ttc_s": self.ttc_s,
                "deviation_m": self.deviation_m, "contact_m": self.contact_m,
                "ttc_cap_s": self.ttc_cap_s, "scale_m": self.scale_m, "scale_s": self.scale_s}

    def validate(self) -> RuleEstimator:
        """Check every setting, naming it (also called by :meth:`fit`)."""
        check_choice("model.rule", self.rule, RULES)
        if self.arch != "rule":
            raise ConfigError(f"model.arch: a rule model's arch is 'rule', got {self.arch!r}")
        # the network checks the limits and scales, on stand-in columns
        RuleNet(3, self.rule, 0, 1, 2, **self._limits())
        return self

    def fit(self, X: np.ndarray, y: np.ndarray | None = None,
            sample_weight: np.ndarray | None = None, *,
            feature_names: Sequence[str] | None = None,
            feature_mean: np.ndarray | None = None, feature_std: np.ndarray | None = None,
            navfail_meta: dict | None = None, checkpoint_dir: str | None = None,
            **_: Any) -> RuleEstimator:
        self.validate()
        # labels and weights are checked as a learned model's are, though a rule reads
        # neither: a fault in them is the caller's, whichever model is chosen
        if y is None:  # a rule learns nothing from labels: it may be fitted without
            from sklearn.utils.validation import validate_data

            X = validate_data(self, X, dtype=[np.float32, np.float64])
            self.classes_ = np.array([0, 1])
        else:
            X, _, _ = self._fit_inputs(X, y, sample_weight)
        n = int(X.shape[-1])
        names = tuple(feature_names) if feature_names is not None else FEATURE_NAMES
        if len(names) != n:
            raise ConfigError(f"feature_names: {len(names)} names for {n} feature columns")
        r = self.rule
        cols = {"clearance_column": -1, "trend_column": -1, "deviation_column": -1}
        if r in ("clearance", "ttc", "any"):
            cols["clearance_column"] = _column(names, CLEARANCE_FEATURES, r, "clearance")
        if r == "clearance_window":
            cols["clearance_column"] = _column(names, WINDOW_CLEARANCE_FEATURES, r,
                                               "window's smallest clearance")
        if r in ("ttc", "any"):
            cols["trend_column"] = _column(names, TREND_FEATURES, r, "clearance's trend")
        if r in ("deviation", "any"):
            cols["deviation_column"] = _column(names, DEVIATION_FEATURES, r, "path deviation")
        self.net_settings_ = {"rule": r, **cols, **self._limits()}
        net = RuleNet(n, **self.net_settings_)
        if feature_mean is not None:
            net.feature_mean.copy_(torch.as_tensor(np.asarray(feature_mean, np.float32)))
        if feature_std is not None:
            net.feature_std.copy_(torch.as_tensor(np.asarray(feature_std, np.float32)))
        self.net_ = net.eval()
        self.best_checkpoint_: str | None = None
        if checkpoint_dir:
            n_channels = len((navfail_meta or {}).get("channels") or ())
            self.best_checkpoint_ = str(self.save_checkpoint(
                Path(checkpoint_dir) / "best.ckpt", n_channels, navfail_meta))
        return self

    @property
    def monitor_net(self) -> RuleNet:
        """The network a monitor of this rule holds."""
        return self.net_

    def save_checkpoint(self, path: Path, n_channels: int, navfail_meta: dict | None) -> Path:
        """Write the rule as a checkpoint (atomically) that export reads as it reads a
        Lightning model's: architecture, settings, the scaler buffers and the record."""
        ck = {"hyper_parameters": {"arch": "rule", "n_features": self.n_features_in_,
                                   "n_channels": n_channels, "net": dict(self.net_settings_)},
              "state_dict": {f"net.{k}": v.clone() for k, v in self.net_.state_dict().items()},
              "navfail": dict(navfail_meta or {})}
        path.parent.mkdir(parents=True, exist_ok=True)
        return atomic_write_bytes(path, lambda buf: torch.save(ck, buf))

    def decision_function(self, X: np.ndarray) -> np.ndarray:
        """The rule's margins (logits), float64."""
        X = self._predict_input(X)
        with torch.no_grad():
            z = torch.as_tensor(np.asarray(X, dtype=np.float32))
            return self.net_(z).double().numpy()

    def positive_proba(self, X: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            z = torch.as_tensor(np.asarray(X, dtype=np.float32))
            return torch.sigmoid(self.net_(z)).double().numpy()
