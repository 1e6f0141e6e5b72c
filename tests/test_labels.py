import numpy as np
import pytest

from navfail import labels


@pytest.mark.parametrize(
    ("d", "dev", "level"),
    [
        (0.80, 0.0, labels.NORMAL),  # exactly at the near-miss threshold: not yet
        (0.7999, 0.0, labels.NEAR_MISS),
        (0.8001, 0.0, labels.NORMAL),
        (0.20, 0.0, labels.NEAR_MISS),  # exactly at the contact threshold: near-miss
        (0.1999, 0.0, labels.COLLISION),
        (-0.1, 0.0, labels.COLLISION),
        (5.0, 3.0, labels.NORMAL),
        (5.0, 3.0001, labels.PATH_DEVIATION),
        (0.5, 4.0, labels.NEAR_MISS),  # worst level wins
        (0.1, 4.0, labels.COLLISION),
    ],
)
def test_severity_thresholds(d, dev, level):
    assert labels.severity(np.array([d]), np.array([dev]))[0] == level


def test_costs_follow_ratio():
    lv = np.array([0, 1, 2, 3])
    assert labels.cost_of(lv).tolist() == [0, 1, 5, 25]
    assert labels.cost_of(lv, (1, 2, 5)).tolist() == [0, 1, 2, 5]
    with pytest.raises(ValueError, match="cost_ratio"):
        labels.cost_of(lv, (1, 2))


def test_shape_mismatch_is_an_error():
    with pytest.raises(ValueError, match="path_deviation"):
        labels.severity(np.zeros(3), np.zeros(2))


def test_shares_sum_to_one():
    s = labels.severity_shares(np.array([0, 0, 1, 2, 3, 3]))
    assert sum(s.values()) == pytest.approx(1.0)
    assert s["collision"] == pytest.approx(2 / 6)
