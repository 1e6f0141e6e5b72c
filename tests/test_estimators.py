"""navfail's models are scikit-learn estimators: clone, Pipeline, cross_validate."""

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.model_selection import GroupKFold, cross_validate
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler

from navfail.checks import ConfigError
from navfail.models import LightningEstimator, RandomForestEstimator, XGBoostEstimator


@pytest.fixture(scope="module")
def table():
    from navfail.data.simulated import build_sim_table
    from navfail.sim import SimConfig, simulate

    cfg = SimConfig.from_dict({"n_episodes": 60})
    return build_sim_table(simulate(cfg, 0), cfg, n_normal=1500)


ESTIMATORS = [
    lambda: LightningEstimator(arch="lr", max_epochs=5, trainer={"enable_progress_bar": False}),
    lambda: LightningEstimator(arch="mlp", net={"hidden": [16]}, max_epochs=20, patience=0,
                               trainer={"enable_progress_bar": False}),
    lambda: RandomForestEstimator(n_estimators=20, max_depth=4, min_samples_leaf=2),
    lambda: XGBoostEstimator(n_estimators=20, scale_pos_weight="balanced", subsample=0.9),
]


@pytest.mark.parametrize("make", ESTIMATORS, ids=["lr", "mlp", "rf", "xgb"])
def test_cross_validate_a_pipeline_with_episode_groups(make, table):
    """A navfail model inside a Pipeline, cross-validated by scikit-learn over episode
    groups with per-sample weights routed to the model; clone keeps every setting."""
    est = make()
    twin = clone(est)
    assert twin is not est and twin.get_params() == est.get_params()
    pipe = Pipeline([("scale", StandardScaler()), ("model", est)])
    w = np.where(table.target == 1, 3.0, 1.0)
    out = cross_validate(pipe, table.features, table.target, groups=table.group,
                         cv=GroupKFold(n_splits=3), scoring="roc_auc",
                         params={"model__sample_weight": w}, error_score="raise")
    assert out["test_score"].shape == (3,) and (out["test_score"] > 0.7).all(), out


def test_settings_are_checked_in_fit_and_set_params_reaches_them(table):
    est = XGBoostEstimator(n_estimators=0)  # stored as given, as scikit-learn asks
    with pytest.raises(ConfigError, match=r"model\.n_estimators"):
        est.fit(table.features, table.target)
    est.set_params(n_estimators=5, max_bin=64)
    assert est.get_params()["max_bin"] == 64
    assert est.fit(table.features, table.target).predict(table.features).shape == (len(table),)
    assert est.feature_importances_.shape == (table.features.shape[1],)
    with pytest.raises(ConfigError, match=r"model\.bogus: unknown XGBoost setting"):
        XGBoostEstimator(bogus=1).fit(table.features, table.target)
    with pytest.raises(ConfigError, match=r"model\.max_epochs"):
        LightningEstimator(max_epochs=0).validate()


def test_library_settings_that_navfail_sets_itself(table):
    """``random_state`` is the run's seed (a second one is refused, by name, before the
    fit); XGBoost's own ``tree_method`` may be overridden."""
    with pytest.raises(ConfigError, match=r"model\.random_state: set from the run's seed"):
        RandomForestEstimator(n_estimators=5, random_state=1).validate()
    with pytest.raises(ConfigError, match=r"model\.random_state"):
        XGBoostEstimator(n_estimators=5, random_state=1).fit(table.features, table.target)
    est = XGBoostEstimator(n_estimators=5, tree_method="exact").fit(table.features,
                                                                   table.target)
    assert est.model_.get_params()["tree_method"] == "exact"


def test_a_forest_draws_at_most_max_samples_windows_per_tree():
    """A whole ``max_samples`` caps each tree's bootstrap draw; a table with fewer
    windows draws them all, as with ``max_samples=None``."""
    rng = np.random.default_rng(0)
    X = rng.normal(size=(300, 4)).astype(np.float32)
    y = (X[:, 0] + 0.3 * rng.normal(size=300) > 0).astype(np.int64)
    # one job: with several, scikit-learn sums the trees' votes in whichever order its
    # threads finish, which can change the last bit
    kw = {"n_estimators": 5, "max_depth": 4, "n_jobs": 1}
    whole = RandomForestEstimator(**kw, max_samples=None).fit(X, y)
    capped = RandomForestEstimator(**kw, max_samples=1000).fit(X, y)
    # the same forest; its votes summed to the last bit alike except once, in a fresh
    # clone's full suite (not reproduced alone): compared to 1e-12
    assert np.allclose(whole.predict_proba(X), capped.predict_proba(X), rtol=0, atol=1e-12)
    small = RandomForestEstimator(**kw, max_samples=50).fit(X, y)
    assert small.model_.max_samples == 50
    assert not np.array_equal(whole.predict_proba(X), small.predict_proba(X))


@pytest.mark.parametrize("make", ESTIMATORS, ids=["lr", "mlp", "rf", "xgb"])
def test_fit_refuses_what_it_cannot_learn_from_by_name(make, table):
    """Features that are not numbers, one class, a width other than the fit's at
    prediction, all-zero weights: each a ValueError naming it, never a model that
    predicts NaN or an IndexError later."""
    X, y = table.features[:400].copy(), table.target[:400]
    X[3, 2] = np.nan
    with pytest.raises(ValueError, match="Input X contains NaN"):
        make().fit(X, y)
    with pytest.raises(ValueError, match=r"Only binary classification is supported.*1 class"):
        make().fit(table.features[:50], np.zeros(50, dtype=int))
    with pytest.raises(ValueError, match=r"weight.*zero|zero.*weight"):
        make().fit(table.features[:400], y, sample_weight=np.zeros(400))
    m = make().fit(table.features[:400], y)
    assert m.n_features_in_ == table.features.shape[1]
    with pytest.raises(ValueError, match="features"):
        m.predict_proba(table.features[:5, :20])
    bad = table.features[:5].copy()
    bad[0, 0] = np.inf
    with pytest.raises(ValueError, match="infinity"):
        m.predict_proba(bad)
