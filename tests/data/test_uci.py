import shutil

import numpy as np
import pytest

from navfail.data import uci
from navfail.data.splits import fold_indices


def test_shipped_file_loads_and_verifies():
    r, labels = uci.load_readings()
    assert r.shape == (5456, 24)
    counts = {k: int((labels == k).sum()) for k in uci.LABEL_COST}
    assert counts == {"Move-Forward": 2205, "Slight-Right-Turn": 826,
                      "Slight-Left-Turn": 328, "Sharp-Right-Turn": 2097}
    assert (uci.DATA_DIR / "README.md").read_text().count("CC BY 4.0") >= 1


def test_modified_or_malformed_file_is_reported(tmp_path):
    p = tmp_path / "copy.data"
    shutil.copy(uci.DEFAULT_PATH, p)
    raw = p.read_bytes()
    p.write_bytes(raw.replace(b"Move-Forward", b"Move-Forwards", 1))
    with pytest.raises(uci.UCIDataError, match=r"copy\.data: sha256"):
        uci.load_readings(p)
    with pytest.raises(uci.UCIDataError, match="line 66: unknown label 'Move-Forwards'; allowed"):
        uci.load_readings(p, verify=False)
    p.write_bytes(b"0.1,0.2,Move-Forward\r\n")
    with pytest.raises(uci.UCIDataError, match="line 1: expected 24 readings"):
        uci.load_readings(p, verify=False)
    with pytest.raises(uci.UCIDataError, match="cannot read"):
        uci.load_readings(tmp_path / "missing.data")


def test_table_labels_look_ahead_five_steps():
    t = uci.build_uci_table()
    r, labels = uci.load_readings()
    assert len(t) == 5456 - 10 - 5 + 1 and t.features.shape == (len(t), 20)
    cost = np.array([uci.LABEL_COST[k] for k in labels])
    for i in (0, 100, 3000, len(t) - 1):
        end = t.order[i]
        assert t.cost[i] == cost[end + 1:end + 6].max()
        np.testing.assert_array_equal(t.raw[i], r[end - 9:end + 1])
    assert set(np.unique(t.cost)) == {0.0, 1.0, 5.0}
    assert t.feature_names == uci.UCI_FEATURE_NAMES and len(set(t.feature_names)) == 20


def test_uci_protocols():
    t = uci.build_uci_table()
    strat = fold_indices(t, 0, protocol="stratified", seed=0)
    assert abs(t.target[strat.test].mean() - t.target.mean()) < 0.01
    blocked = fold_indices(t, 2, protocol="blocked", gap=15)
    gap = np.abs(t.order[blocked.fit][:, None] - t.order[blocked.test][None, :]).min()
    assert gap > 15


def test_uci_refuses_episode_folds_and_defaults_to_its_protocol():
    t = uci.build_uci_table()
    with pytest.raises(ValueError, match="group_kfold needs episodes"):
        fold_indices(t, 0, protocol="group_kfold")
    default = fold_indices(t, 0)
    strat = fold_indices(t, 0, protocol="stratified")
    assert np.array_equal(default.test, strat.test)


def test_blocked_validation_and_calibration_keep_the_gap():
    t = uci.build_uci_table()
    for fold in range(5):
        ix = fold_indices(t, fold, protocol="blocked", gap=15, val_fraction=0.15,
                          cal_fraction=0.2)
        parts = {"val": ix.val, "cal": ix.calibration, "test": ix.test}
        for name, held in parts.items():
            d = np.abs(t.order[ix.fit][:, None] - t.order[held][None, :]).min()
            assert d > 15, (fold, name, d)


@pytest.mark.parametrize("field,value,message", [
    ("window", "ten", "data.window: must be an integer >= 2"),
    ("window", 3.7, "data.window: must be an integer >= 2"),
    ("horizon", 0, "data.horizon: must be an integer >= 1"),
    ("verify", "false", "data.verify: must be true or false"),
])
def test_uci_config_fields_are_checked(field, value, message):
    from navfail.data.load import load_table

    with pytest.raises(ValueError, match=message):
        load_table({"kind": "uci", field: value}, 0, None)
