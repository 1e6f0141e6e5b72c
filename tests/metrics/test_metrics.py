"""Safety metrics against independent NumPy / scikit-learn references."""

import numpy as np
import pytest
import torch
from sklearn.metrics import f1_score, recall_score

import navfail.metrics as M
from navfail.metrics import functional as F

FUNCS = {
    "hsr": (M.high_severity_recall, M.HighSeverityRecall),
    "collision": (M.collision_recall, M.CollisionRecall),
    "cdr": (M.cost_detection_rate, M.CostDetectionRate),
    "missed": (M.missed_cost, M.MissedCost),
    "cwf1": (M.cost_weighted_f1, M.CostWeightedF1),
    "fpr": (M.false_positive_rate, M.FalsePositiveRate),
}


def numpy_reference(name, p, y, c, threshold=0.5):
    """Straight from the paper's definitions, in NumPy."""
    hard = p >= threshold
    y = y.astype(bool)
    with np.errstate(invalid="ignore", divide="ignore"):
        if name == "hsr":
            s = y & (c >= 5)
            return hard[s].sum() / s.sum() if s.sum() else np.nan
        if name == "collision":
            s = y & (c >= 25)
            return hard[s].sum() / s.sum() if s.sum() else np.nan
        if name == "missed":
            return c[y & ~hard].sum()
        if name == "cdr":
            tot = c[y].sum()
            return 1 - c[y & ~hard].sum() / tot if tot else np.nan
        if name == "cwf1":
            w = 1 + c
            tp, fn = w[hard & y].sum(), w[~hard & y].sum()
            fp = (hard & ~y).sum()
            return 2 * tp / (2 * tp + fp + fn) if (2 * tp + fp + fn) else np.nan
        if name == "fpr":
            return (hard & ~y).sum() / (~y).sum() if (~y).sum() else np.nan
    raise KeyError(name)


def random_case(rng, n):
    y = (rng.random(n) < 0.4).astype(np.int64)
    c = np.where(y == 1, rng.choice([1.0, 5.0, 25.0], n, p=[0.5, 0.4, 0.1]), 0.0)
    p = np.clip(rng.random(n) * 0.6 + 0.4 * y * rng.random(n), 0, 1)
    return p, y, c


@pytest.mark.parametrize("name", list(FUNCS))
@pytest.mark.parametrize("seed", range(5))
def test_against_numpy_reference_random(name, seed):
    rng = np.random.default_rng(seed)
    p, y, c = random_case(rng, int(rng.integers(5, 400)))
    thr = float(rng.choice([0.3, 0.5, 0.7]))
    fn, _ = FUNCS[name]
    got = float(fn(p, y, c, threshold=thr))
    ref = numpy_reference(name, p, y, c, thr)
    assert np.isnan(got) == np.isnan(ref)
    if not np.isnan(ref):
        assert got == pytest.approx(ref, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_against_sklearn(seed):
    p, y, c = random_case(np.random.default_rng(seed), 300)
    hard = (p >= 0.5).astype(int)
    hs = c >= 5
    assert float(M.high_severity_recall(p, y, c)) == pytest.approx(
        recall_score(y[hs], hard[hs]))
    assert float(M.cost_weighted_f1(p, y, c)) == pytest.approx(
        f1_score(y, hard, sample_weight=1 + c))


def test_hand_computed_case():
    p = np.array([0.9, 0.4, 0.6, 0.3, 0.8, 0.1])
    y = np.array([1, 1, 1, 1, 0, 0])
    c = np.array([25.0, 25.0, 5.0, 1.0, 0.0, 0.0])
    assert float(M.high_severity_recall(p, y, c)) == pytest.approx(2 / 3)
    assert float(M.collision_recall(p, y, c)) == pytest.approx(1 / 2)
    assert float(M.missed_cost(p, y, c)) == pytest.approx(26.0)
    assert float(M.cost_detection_rate(p, y, c)) == pytest.approx(1 - 26 / 56)
    # tp = 26 + 6 = 32, fn = 26 + 2 = 28, fp = 1
    assert float(M.cost_weighted_f1(p, y, c)) == pytest.approx(64 / (64 + 1 + 28))
    assert float(M.false_positive_rate(p, y, c)) == pytest.approx(0.5)
    # threshold moves the decision
    assert float(M.high_severity_recall(p, y, c, threshold=0.35)) == pytest.approx(1.0)


def test_torch_numpy_and_labels_agree():
    p, y, c = random_case(np.random.default_rng(9), 200)
    hard = (p >= 0.5).astype(np.int64)
    for name, (fn, _) in FUNCS.items():
        a = float(fn(p, y, c))
        b = float(fn(torch.tensor(p), torch.tensor(y), torch.tensor(c)))
        d = float(fn(hard, y, c))
        e = float(fn(torch.tensor(hard.astype(bool)), torch.tensor(y.astype(bool)), c))
        assert a == pytest.approx(b, nan_ok=True), name
        assert a == pytest.approx(d, nan_ok=True), name
        assert a == pytest.approx(e, nan_ok=True), name


@pytest.mark.parametrize("name", list(FUNCS))
def test_class_accumulation_equals_one_call(name):
    p, y, c = random_case(np.random.default_rng(3), 500)
    fn, cls = FUNCS[name]
    m = cls(threshold=0.4)
    for a in range(0, 500, 73):
        m.update(torch.tensor(p[a:a + 73]), torch.tensor(y[a:a + 73]),
                 torch.tensor(c[a:a + 73]))
    assert float(m.compute()) == pytest.approx(float(fn(p, y, c, threshold=0.4)), rel=1e-12)
    m.reset()
    m.update(torch.tensor(p), torch.tensor(y), torch.tensor(c))
    assert float(m.compute()) == pytest.approx(float(fn(p, y, c, threshold=0.4)), rel=1e-12)


def test_class_attributes():
    # a rate of detections is better high; a cost or a false-alarm rate is better low
    better_high = {"hsr": True, "collision": True, "cdr": True, "missed": False,
                   "cwf1": True, "fpr": False}
    assert set(better_high) == set(FUNCS)
    for name, (_, cls) in FUNCS.items():
        m = cls()
        assert m.full_state_update is False
        assert m.higher_is_better is better_high[name], name
        for s in m._defaults:
            assert m._reductions[s] is not None


def test_empty_subsets_are_nan_not_zero():
    p = np.array([0.9, 0.1])
    y = np.array([1, 0])
    c = np.array([1.0, 0.0])  # no high-severity, no collision
    assert torch.isnan(M.high_severity_recall(p, y, c))
    assert torch.isnan(M.collision_recall(p, y, c))
    neg = np.array([0.9, 0.1]), np.array([0, 0]), np.array([0.0, 0.0])
    assert torch.isnan(M.cost_detection_rate(*neg))
    assert float(M.missed_cost(*neg)) == 0.0
    assert torch.isnan(M.false_positive_rate(np.array([0.9]), np.array([1]), np.array([5.0])))
    empty = np.zeros(0), np.zeros(0, dtype=int), np.zeros(0)
    assert torch.isnan(M.cost_weighted_f1(*empty))
    m = M.HighSeverityRecall()
    m.update(torch.tensor([0.9]), torch.tensor([1]), torch.tensor([1.0]))
    assert torch.isnan(m.compute())


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((np.zeros(3), np.zeros(2), np.zeros(3)), "shapes differ"),
        ((np.array([0.5]), np.array([1]), np.array([-1.0])), "cost: must be >= 0"),
        ((np.array([0.5]), np.array([1]), np.array([0.0])), "positive .* cost > 0"),
        ((np.array([0.5]), np.array([0]), np.array([5.0])), "negatives .* cost 0"),
        ((np.array([1.5]), np.array([1]), np.array([5.0])), "preds: probabilities"),
        ((np.array([np.nan]), np.array([1]), np.array([5.0])), "preds: contains NaN"),
        ((np.array([2]), np.array([1]), np.array([5.0])), "preds: integer"),
        ((np.array([0.5]), np.array([2]), np.array([5.0])), "target: must be 0 or 1"),
        ((np.array([0.5]), np.array([1]), np.array([np.inf])), "cost: contains NaN"),
        (("abc", np.array([1]), np.array([5.0])), "preds"),
    ],
)
def test_bad_inputs_raise(args, match):
    with pytest.raises(ValueError, match=match):
        M.high_severity_recall(*args)


def test_bad_arguments_raise():
    with pytest.raises(ValueError, match="threshold"):
        M.HighSeverityRecall(threshold=1.5)
    with pytest.raises(ValueError, match="threshold"):
        M.missed_cost([1], [1], [1.0], threshold=-0.1)
    with pytest.raises(ValueError, match="min_cost"):
        M.HighSeverityRecall(min_cost=0)
    with pytest.raises(ValueError, match="min_cost"):
        F.high_severity_recall([1], [1], [5.0], min_cost=float("nan"))


@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_metrics_and_monitor_import_without_the_simulator_or_lightning():
    import subprocess
    import sys

    # and the monitor runtime (export, streaming) needs neither the simulator nor Lightning
    code = ("import sys, navfail.metrics as m; "
            "assert 'numba' not in sys.modules and 'navfail.sim' not in sys.modules; "
            "import navfail.training.export, navfail.monitor.streaming; "
            "assert 'lightning' not in sys.modules and 'navfail.sim' not in sys.modules; "
            "print(float(m.missed_cost([0], [1], [5.0])))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "5.0"


def test_validate_args_off_gives_the_same_numbers_and_sweeps_check_once():
    from navfail.metrics.sweeps import threshold_sweep

    rng = np.random.default_rng(3)
    y = (rng.random(500) < 0.4).astype(np.int64)
    c = np.where(y == 1, rng.choice([1.0, 5.0, 25.0], 500), 0.0)
    p = rng.random(500)
    for fn in (F.high_severity_recall, F.collision_recall, F.missed_cost,
               F.cost_detection_rate, F.cost_weighted_f1, F.false_positive_rate):
        for t in (0.0, 0.3, 0.5, 1.0):
            assert float(fn(p, y, c, threshold=t)) == float(
                fn(p, y, c, threshold=t, validate_args=False)), fn.__name__
    s = threshold_sweep(p, y, c, thresholds=[0.2, 0.5])
    assert s["cw_f1"][1] == float(F.cost_weighted_f1(p, y, c))
    with pytest.raises(ValueError, match="preds: probabilities must lie in"):
        threshold_sweep(p * 2, y, c)
    with pytest.raises(ValueError, match="threshold: must be a finite number in"):
        threshold_sweep(p, y, c, thresholds=[0.5, 1.5])
    m = M.HighSeverityRecall(validate_args=False)
    m.update(torch.from_numpy(p), torch.from_numpy(y), torch.from_numpy(c))
    assert float(m.compute()) == float(F.high_severity_recall(p, y, c))


def test_episode_sums_add_up_to_the_metrics():
    rng = np.random.default_rng(4)
    y = (rng.random(800) < 0.4).astype(np.int64)
    c = np.where(y == 1, rng.choice([1.0, 5.0, 25.0], 800), 0.0)
    p, g = rng.random(800), rng.integers(0, 40, 800)
    s = F.episode_sums(p, y, c, g, threshold=0.4)
    assert len(s["high"]) == len(np.unique(g))
    assert s["detected"].sum() / s["high"].sum() == pytest.approx(
        float(F.high_severity_recall(p, y, c, threshold=0.4)), abs=1e-15)
    assert s["fp"].sum() / s["negatives"].sum() == pytest.approx(
        float(F.false_positive_rate(p, y, c, threshold=0.4)), abs=1e-15)
    assert s["missed_cost"].sum() == float(F.missed_cost(p, y, c, threshold=0.4))
    one = g == g[0]
    assert s["missed_cost"][np.searchsorted(np.unique(g), g[0])] == float(
        F.missed_cost(p[one], y[one], c[one], threshold=0.4))
    with pytest.raises(ValueError, match="episode: length"):
        F.episode_sums(p, y, c, g[:-1])


def test_evaluate_gives_scikit_learns_standard_metrics_bit_for_bit():
    """accuracy, precision, recall and F1 from the confusion counts: the bytes of
    scikit-learn's functions (zero_division=NaN), edge cases included; a target that is
    not 0/1 is refused by name."""
    from sklearn.metrics import accuracy_score, f1_score, precision_score, recall_score

    from navfail.metrics.evaluation import evaluate

    rng = np.random.default_rng(3)
    cases = []
    for n in (1, 2, 7, 100, 4001):
        for share in (0.0, 0.03, 0.5, 1.0):
            y = (rng.random(n) < share).astype(np.int64)
            cases += [(rng.random(n), y), (np.zeros(n), y), (np.ones(n), y)]
    for p, y in cases:
        c = np.where(y > 0, 25.0, 0.0)
        for t in (0.0, 0.3, 0.5, 1.0):
            got, hard = evaluate(p, y, c, threshold=t), (p >= t).astype(np.int64)
            want = {"accuracy": accuracy_score(y, hard),
                    "precision": precision_score(y, hard, zero_division=np.nan),
                    "recall": recall_score(y, hard, zero_division=np.nan),
                    "f1": f1_score(y, hard, zero_division=np.nan)}
            for k, v in want.items():
                assert np.float64(got[k]).tobytes() == np.float64(v).tobytes(), (k, got[k], v)
    with pytest.raises(ValueError, match="target: must be 0"):
        evaluate(np.array([0.5, 0.5]), np.array([0, 2]), np.array([0.0, 1.0]))
    with pytest.raises(ValueError, match="lengths differ"):
        evaluate(np.zeros(3), np.zeros(2, np.int64), np.zeros(3))
    p, y = rng.random(50), np.arange(50) % 2  # a column of probabilities: a flat vector
    c = np.where(y > 0, 25.0, 0.0)
    assert evaluate(p[:, None], y, c) == evaluate(p, y, c)
