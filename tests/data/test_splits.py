import numpy as np
import pytest
import torch

from navfail.data import splits
from navfail.data.datamodules import NavDataModule
from navfail.data.simulated import build_sim_table
from navfail.data.splits import fold_indices
from navfail.sim import SimConfig, simulate
from navfail.weighting import sample_weights


@pytest.fixture(scope="module")
def table():
    cfg = SimConfig.from_dict({"n_episodes": 40})
    return build_sim_table(simulate(cfg, 0), cfg, n_normal=2000, seed=0)


def test_group_kfold_never_shares_an_episode(table):
    folds = splits.group_kfold(table.group, 5)
    seen = np.concatenate([te for _, te in folds])
    assert np.array_equal(np.sort(seen), np.arange(len(table)))  # every sample tested once
    for tr, te in folds:
        splits.check_disjoint(tr, te, table.group)
        assert not set(table.group[tr]) & set(table.group[te])


def test_nested_partitions_are_disjoint_by_episode(table):
    for fold in range(5):
        ix = fold_indices(table, fold, val_fraction=0.15, cal_fraction=0.2, seed=3)
        parts = [ix.fit, ix.val, ix.calibration, ix.test]
        for i in range(4):
            for j in range(i + 1, 4):
                assert not set(table.group[parts[i]]) & set(table.group[parts[j]])
        assert sum(map(len, parts)) == len(table)
        n_train_eps = len(np.unique(table.group[np.concatenate(parts[:3])]))
        assert len(np.unique(table.group[ix.calibration])) == round(0.2 * n_train_eps)


def test_splits_are_deterministic(table):
    a = fold_indices(table, 1, val_fraction=0.15, cal_fraction=0.2, seed=5)
    b = fold_indices(table, 1, val_fraction=0.15, cal_fraction=0.2, seed=5)
    assert all(np.array_equal(getattr(a, k), getattr(b, k)) for k in ("fit", "val", "test"))


def test_blocked_folds_leave_a_gap():
    for tr, te in splits.blocked_kfold(1000, 5, gap=15):
        d = np.abs(tr[:, None] - te[None, :]).min()
        assert d > 15 or len(tr) == 0
        assert np.all(np.diff(te) == 1)


def test_bad_fold_arguments(table):
    with pytest.raises(ValueError, match=r"fold: must be an integer in \[0, 4\]"):
        fold_indices(table, 5)
    with pytest.raises(ValueError, match="protocol: unknown 'random'; allowed"):
        fold_indices(table, 0, protocol="random")
    with pytest.raises(ValueError, match="n_folds"):
        splits.group_kfold(np.zeros(10), 5)
    with pytest.raises(ValueError, match="cal_fraction"):
        fold_indices(table, 0, cal_fraction=1.5)
    neg = table.subset(np.where(table.target == 0)[0])
    with pytest.raises(ValueError, match="no positive"):
        fold_indices(neg, 0)


def test_scaler_never_sees_test_data(table):
    dm = NavDataModule(table, fold=2, val_fraction=0.15, weighting="adaptive")
    dm.setup()
    fit = table.features[dm.idx.fit].astype(np.float64)
    np.testing.assert_allclose(dm.feature_scaler.mean, fit.mean(0), rtol=1e-5, atol=1e-6)
    everything = table.features.astype(np.float64).mean(0)
    assert not np.allclose(dm.feature_scaler.mean, everything, rtol=1e-6, atol=1e-7)
    # standardised training features have zero mean; U is scaled by the fit range
    x = dm.dataset("fit").tensors["features"].numpy()
    np.testing.assert_allclose(x.mean(0), 0, atol=1e-4)
    u = dm.dataset("fit").tensors["context"][:, 1].numpy()
    assert u.min() == 0.0 and u.max() == pytest.approx(1.0)


def test_batches_are_slices_with_weights(table):
    dm = NavDataModule(table, fold=0, batch_size=256,
                       weight_fn=lambda c, ctx, y: sample_weights("adaptive", c, ctx))
    dm.setup()
    batch = next(iter(dm.train_dataloader()))
    assert batch["features"].shape == (256, 21)
    assert batch["raw"].shape == (256, 10, 11)  # five ranges and the clearance channel
    assert set(batch) >= {"target", "cost", "context", "weight", "group"}
    w = dm.dataset("fit").tensors["weight"].numpy()
    assert w.mean() == pytest.approx(1.0, rel=1e-5)
    assert np.all(dm.dataset("test").tensors["weight"].numpy() == 1.0)
    n = sum(len(b["target"]) for b in dm.test_dataloader())
    assert n == len(dm.idx.test)


@pytest.mark.parametrize("keys", [None, ("features", "target", "weight", "cost")])
def test_release_frees_the_tensors_and_a_later_call_rebuilds_them(table, keys):
    dm = NavDataModule(table, fold=0, val_fraction=0.15, keys=keys,
                       weighting="adaptive")
    before = dm.dataset("test").tensors["features"].clone()
    loader_ds = dm.train_dataloader().dataset
    assert set(next(iter(dm.train_dataloader()))) == set(keys or dm.dataset("fit").tensors)
    dm.release()
    assert loader_ds.tensors == {}  # what a finished trainer's loader still refers to
    assert torch.equal(dm.dataset("test").tensors["features"], before)


def test_the_data_module_needs_a_weighting(table):
    """No silent default scheme: the caller names one (or 'none', or a weight_fn)."""
    from navfail.checks import ConfigError

    with pytest.raises(ConfigError, match="weighting: name the weighting scheme"):
        NavDataModule(table, fold=0)
    dm = NavDataModule(table, fold=0, weighting="none")
    dm.setup()
    assert float(dm.dataset("fit").tensors["weight"].std()) == 0.0
