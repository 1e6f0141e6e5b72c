"""Every navfail estimator passes scikit-learn's own conformance suite
(:func:`sklearn.utils.estimator_checks.parametrize_with_checks`), built from the model
configs users train with (fewer trees and epochs). The checks that cannot apply to a
method are declared on its class (``expected_failed_checks``), each with its reason."""

from __future__ import annotations

import logging

import yaml
from sklearn.utils.estimator_checks import parametrize_with_checks

from navfail.models.factory import estimator_factory
from tests.conftest import ROOT

#: Smaller than the configs' defaults, so that the suite stays fast.
SMALL = {"lr": {}, "mlp": {"max_epochs": 20, "patience": 0},
         "xgb": {"n_estimators": 10, "n_jobs": 1}, "rf": {"n_estimators": 10, "n_jobs": 1},
         "rule_clearance": {}}


def _from_config(name: str):
    cfg = yaml.safe_load((ROOT / "configs" / "model" / f"{name}.yaml").read_text())
    cfg.pop("defaults", None)
    return estimator_factory(cfg | SMALL[name])()


logging.getLogger("lightning.pytorch").setLevel(logging.WARNING)
ESTIMATORS = [_from_config(n) for n in SMALL]


@parametrize_with_checks(ESTIMATORS,
                         expected_failed_checks=lambda est: est.expected_failed_checks)
def test_scikit_learn_conformance(estimator, check):
    check(estimator)
