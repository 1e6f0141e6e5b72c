"""Decision thresholds chosen on calibration data (paper section 4.4), and conformal
risk control of the missed consequence cost (beyond the paper).

Thresholds are selected on held-out *calibration* episodes and then frozen
before the test fold is scored, so no test label touches the operating point.

>>> import numpy as np
>>> p = np.array([0.1, 0.2, 0.3, 0.4, 0.9, 0.8])
>>> y = np.array([0, 0, 0, 0, 1, 1])
>>> t = threshold_for_fpr(p, y, 0.25)
>>> float(((p >= t) & (y == 0)).sum() / (y == 0).sum())
0.25
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass, field

import numpy as np

from navfail.checks import (
    ConfigError,
    bounds,
    check_choice,
    check_int,
    check_number,
    from_mapping,
)
from navfail.labels import CostLevels
from navfail.metrics.sweeps import threshold_sweep


def _check(proba: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    p = np.asarray(proba, dtype=np.float64).reshape(-1)
    y = np.asarray(target).astype(np.int64).reshape(-1)
    if p.shape != y.shape:
        raise ConfigError(f"target: shape {y.shape} differs from proba {p.shape}")
    if len(p) == 0:
        raise ConfigError("proba: no calibration samples")
    return p, y


def threshold_for_fpr(proba: np.ndarray, target: np.ndarray, target_fpr: float) -> float:
    """The lowest threshold whose false-positive rate on these samples is <= ``target_fpr``.

    Alerts are ``proba >= threshold``. With ties the rate can fall below the target;
    it never exceeds it.
    """
    check_number("target_fpr", target_fpr, 0.0, 1.0)
    p, y = _check(proba, target)
    neg = np.sort(p[y == 0])[::-1]
    if len(neg) == 0:
        raise ConfigError("target: calibration samples hold no negative, FPR undefined")
    k = int(np.floor(target_fpr * len(neg) + 1e-9))  # negatives allowed above threshold
    if k >= len(neg):
        return float(min(neg[-1], p.min()))
    # every negative scoring >= threshold is an alarm: sit just above the (k+1)-th
    return float(np.nextafter(neg[k], np.inf))


def threshold_max_cw_f1(proba: np.ndarray, target: np.ndarray, cost: np.ndarray,
                        n_grid: int = 199) -> float:
    """Threshold moving: the threshold in (0, 1) that maximises cost-weighted F1 here."""
    p, y = _check(proba, target)
    grid = np.linspace(0.005, 0.995, n_grid)
    scores = threshold_sweep(p, y, cost, thresholds=grid)["cw_f1"]
    return float(grid[int(np.nanargmax(scores))])


def threshold_min_cost(proba: np.ndarray, target: np.ndarray, cost: np.ndarray,
                       fp_cost: float = 1.0) -> float:
    """A cost-tuned threshold: the one that minimises the total cost on these samples,
    the label cost of every missed positive plus ``fp_cost`` per false alarm (scikit-
    learn's ``TunedThresholdClassifierCV`` with a cost scorer, on calibration episodes).
    Every distinct score is a candidate, and alerting on nothing is one; of equal costs
    the fewest alarms win.

    >>> p, y, c = [0.9, 0.6, 0.4, 0.2], [1, 0, 1, 0], [5.0, 0.0, 1.0, 0.0]
    >>> threshold_min_cost(p, y, c, fp_cost=2.0)  # catching the 1 would cost an alarm of 2
    0.9
    >>> threshold_min_cost(p, y, c, fp_cost=0.5)
    0.4
    """
    fp_cost = check_number("fp_cost", fp_cost, 0.0)
    p, y = _check(proba, target)
    if not np.isfinite(p).all():
        raise ConfigError("proba: holds NaN or infinite scores; a threshold needs finite ones")
    c = np.asarray(cost, dtype=np.float64).reshape(-1)
    if c.shape != p.shape:
        raise ConfigError(f"cost: shape {c.shape} differs from proba {p.shape}")
    order = np.argsort(-p, kind="stable")
    ps, pos = p[order], y[order] == 1
    caught = np.concatenate([[0.0], np.cumsum(np.where(pos, c[order], 0.0))])
    alarms = np.concatenate([[0.0], np.cumsum(~pos)])
    total = caught[-1] - caught + fp_cost * alarms  # alerting on the k highest scores
    cut = np.ones(len(ps) + 1, dtype=bool)  # k only where the next score is lower
    cut[1:-1] = ps[:-1] > ps[1:]
    k = int(np.flatnonzero(cut)[np.argmin(total[cut])])
    return float(np.nextafter(ps[0], np.inf)) if k == 0 else float(ps[k - 1])


# ---------------------------------------------------------------- conformal risk control

#: Losses for :func:`crc_threshold`: which missed windows count.
CRC_LOSSES = ("missed_cost", "missed_high_severity")


@dataclass(frozen=True)
class CRCThreshold:
    """A conformal-risk-control alert threshold and what it was calibrated on."""

    threshold: float
    alpha: float
    loss: str
    n_calibration_episodes: int
    empirical_risk: float  # mean calibration-episode loss at the threshold
    bound: float  # (n / (n + 1)) empirical_risk + 1 / (n + 1) <= alpha

    def as_dict(self) -> dict[str, float | int | str]:
        return {"method": "crc", **asdict(self)}


def episode_losses(cost: np.ndarray, episode: np.ndarray, loss: str = "missed_cost",
                   levels: CostLevels | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Each window's share of its episode's loss if it is missed, and episode indices.

    The loss of an episode at threshold ``t`` is the mean over its windows of
    ``cost * [proba < t] / max_cost``, ``max_cost`` the collision cost of ``levels``
    (default the paper's 1:5:25; ``loss="missed_high_severity"``: only windows of a
    near-miss's cost or more count), so it lies in [0, 1] and never falls as ``t`` rises.
    """
    lv = levels or CostLevels()
    max_cost = lv.collision
    if loss not in CRC_LOSSES:
        raise ConfigError(f"calibration.loss: unknown {loss!r}; allowed: {', '.join(CRC_LOSSES)}")
    c = np.asarray(cost, dtype=np.float64).reshape(-1)
    _, inv, counts = np.unique(np.asarray(episode).reshape(-1), return_inverse=True,
                               return_counts=True)
    if len(c) != len(inv):
        raise ConfigError(f"episode: {len(inv)} ids for {len(c)} windows")
    if not (np.isfinite(c).all() and (c >= 0).all() and (c <= max_cost).all()):
        raise ConfigError(f"cost: must lie in [0, {max_cost:g}] (the collision cost)")
    if loss == "missed_high_severity":
        c = np.where(c >= lv.high_severity, c, 0.0)
    return c / (max_cost * counts[inv]), inv


def realized_risk(proba: np.ndarray, cost: np.ndarray, episode: np.ndarray,
                  threshold: float, loss: str = "missed_cost",
                  levels: CostLevels | None = None) -> float:
    """The realised risk at ``threshold``: the mean over episodes of each episode's loss
    (:func:`episode_losses`), what CRC and Learn-then-Test bound.

    >>> realized_risk([0.9, 0.1, 0.2, 0.8], [25.0, 5.0, 0.0, 0.0], [0, 0, 1, 1], 0.5)
    0.05
    """
    share, inv = episode_losses(cost, episode, loss, levels)
    p = np.asarray(proba, dtype=np.float64).reshape(-1)
    return float((share * (p < threshold)).sum() / (inv.max() + 1))


def check_crc_floor(alpha: float, n: int, where: str = "", hint: str = "") -> None:
    """Refuse an ``alpha`` below ``1 / (n + 1)``, the least risk ``n`` calibration episodes
    can certify, naming the calibration size it would need."""
    if 1.0 / (n + 1) > alpha:
        need = int(np.ceil(1.0 / alpha - 1.0 - 1e-9))
        raise ConfigError(f"calibration.alpha: {alpha:g} is below the attainable floor "
                          f"1/(n+1) = {1.0 / (n + 1):.4g} of n = {n} calibration "
                          f"episodes{where}; it needs at least {need} calibration "
                          f"episodes{hint}")


def crc_threshold(proba: np.ndarray, cost: np.ndarray, episode: np.ndarray, alpha: float,
                  loss: str = "missed_cost", levels: CostLevels | None = None
                  ) -> CRCThreshold:
    """Conformal risk control (Angelopoulos et al., 2022) of the missed consequence cost.

    Alerts are ``proba >= t``. On ``n`` calibration episodes, with ``R_n(t)`` the mean
    episode loss (:func:`episode_losses`: missed cost over the episode's windows,
    normalised by the largest cost, so bounded by ``B = 1``), the threshold is the
    largest ``t`` (the fewest alarms) with ``(n / (n + 1)) R_n(t) + B / (n + 1) <= alpha``.

    Guarantee: if the calibration episodes and a new episode are exchangeable (for
    example drawn i.i.d. from the same scenario distribution), the expected loss of
    the new episode at this threshold is at most ``alpha``, in expectation over the
    draw of calibration and test episodes together (marginal, not conditional on one
    calibration set). Exchangeability holds between episodes, not between the
    overlapping windows of one episode, which is why the loss is one number per
    episode. ``alpha`` below ``1 / (n + 1)`` cannot be certified with ``n`` episodes.

    >>> p = np.array([0.9, 0.2, 0.8, 0.1, 0.7, 0.05] * 50)
    >>> c = np.array([25.0, 0.0, 5.0, 0.0, 1.0, 0.0] * 50)
    >>> ep = np.repeat(np.arange(100), 3)
    >>> r = crc_threshold(p, c, ep, alpha=0.02)  # may miss the 0.7 window (cost 1)
    >>> r.threshold, r.n_calibration_episodes, round(r.bound, 4)
    (0.8, 100, 0.0165)
    >>> crc_threshold(p, c, ep, alpha=0.05).threshold  # and the 0.8 one (cost 5)
    0.9
    """
    a = check_number("calibration.alpha", alpha, 0.0, 1.0, open_low=True, open_high=True)
    p, share, n = _calibration_losses(proba, cost, episode, loss, levels)
    check_crc_floor(a, n)
    thr, risk = _crc_sorted(*_risk_curve(*_sort(p, share), n), n, [a])
    return CRCThreshold(float(thr[0]), a, loss, n, float(risk[0]),
                        float(n / (n + 1) * risk[0] + 1.0 / (n + 1)))


def _calibration_losses(proba: np.ndarray, cost: np.ndarray, episode: np.ndarray,
                        loss: str, levels: CostLevels | None
                        ) -> tuple[np.ndarray, np.ndarray, int]:
    """The checked calibration probabilities, each window's loss share
    (:func:`episode_losses`) and the number of calibration episodes."""
    p = np.asarray(proba, dtype=np.float64).reshape(-1)
    share, inv = episode_losses(cost, episode, loss, levels)
    if len(p) != len(share) or len(p) == 0:
        raise ConfigError(f"proba: {len(p)} values for {len(share)} calibration windows")
    if not np.isfinite(p).all():
        raise ConfigError("proba: calibration probabilities must be finite")
    return p, share, int(inv.max()) + 1


def _sort(p: np.ndarray, share: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    o = np.argsort(p, kind="stable")
    return p[o], share[o]


def _risk_curve(p: np.ndarray, share: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The candidate thresholds and the empirical risk ``R_n`` at each, from calibration
    windows sorted by ``p`` (``share``: each window's loss share, already divided by its
    episode's size).

    Candidates are the distinct probabilities: at ``t = p_j`` the missed windows are
    those with ``p < p_j`` (the exclusive prefix up to ``p_j``'s first occurrence);
    above every probability all are missed, and the candidate is 1.0.
    """
    first = np.flatnonzero(np.r_[True, p[1:] != p[:-1]])
    cum = np.r_[0.0, np.cumsum(share)]
    return np.r_[p[first], 1.0], np.r_[(cum / n)[first], share.sum() / n]


def _crc_sorted(cand: np.ndarray, risks: np.ndarray, n: int,
                alphas: list[float]) -> tuple[np.ndarray, np.ndarray]:
    """CRC thresholds for several ``alphas`` from :func:`_risk_curve`'s candidates and
    risks of ``n`` calibration episodes."""
    ok = n / (n + 1) * risks[None, :] + 1.0 / (n + 1) <= np.asarray(alphas)[:, None] + 1e-12
    # R_n never falls as t rises, so the feasible candidates are a prefix
    last = ok.sum(axis=1) - 1
    return cand[last], risks[last]


class _Windows:
    """Windows sorted by probability: their loss shares and which are negatives and high
    severity, with the counts of each before every position."""

    def __init__(self, p: np.ndarray, share: np.ndarray, neg: np.ndarray,
                 high: np.ndarray) -> None:
        self.p, self.share = p, share
        self.neg_before = np.r_[0, np.cumsum(neg)]
        self.high_before = np.r_[0, np.cumsum(high)]

    def test_scores(self, thr: np.ndarray, cal: np.ndarray, part: _Windows,
                    n_test_episodes: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Realised risk, FPR and HSR at thresholds ``thr`` on the test windows: those of
        these windows not in ``cal``, whose own windows are ``part``. The test windows
        missed at a threshold are the test windows among the first
        ``searchsorted(p, thr)``, so their counts are the whole's minus the part's."""
        k_all = np.searchsorted(self.p, thr, side="left")
        k_cal = np.searchsorted(part.p, thr, side="left")
        upto = int(k_all.max(initial=0))
        cum = np.r_[0.0, np.cumsum(self.share[np.flatnonzero(~cal[:upto])])]
        neg = self.neg_before[-1] - part.neg_before[-1]
        high = self.high_before[-1] - part.high_before[-1]
        neg_missed = self.neg_before[k_all] - part.neg_before[k_cal]
        high_missed = self.high_before[k_all] - part.high_before[k_cal]
        return (cum[k_all - k_cal] / n_test_episodes,
                (neg - neg_missed) / max(int(neg), 1),
                (high - high_missed) / max(int(high), 1))


def crc_split_check(proba: np.ndarray, cost: np.ndarray, target: np.ndarray,
                    episode: np.ndarray, alphas: list[float], n_splits: int = 200,
                    cal_share: float = 0.5, seed: int = 0, loss: str = "missed_cost",
                    levels: CostLevels | None = None, delta: float | None = None
                    ) -> dict[str, np.ndarray | int]:
    """The guarantee checked empirically: over ``n_splits`` random splits of the episodes
    into calibration (``cal_share``) and test, calibrate on one part with
    :func:`crc_threshold`'s rule and measure on the other.

    Returns arrays ``(n_splits, len(alphas))``: ``threshold``, ``realized_risk`` (mean
    test-episode loss), ``fpr`` and ``hsr`` (test windows), NaN where ``alpha`` is below
    the floor ``1 / (n + 1)``; ``n_calibration_episodes``; and ``risk_no_alert``, the mean
    episode loss of a monitor that never alerts (an alpha above it is met by silence).
    With ``delta``, the same splits also calibrate :func:`ltt_threshold`'s rule:
    ``ltt_threshold``, ``ltt_realized_risk`` and ``ltt_fpr`` (every alpha: LTT has no
    floor, it alerts always where it cannot certify). A random split of a fixed set of
    episodes makes calibration and test exchangeable by construction, so the mean
    realised risk over splits should not exceed ``alpha`` beyond Monte-Carlo error (CRC),
    and the share of splits whose realised risk exceeds ``alpha`` should stay near or
    below ``delta`` (LTT; its bound is on the risk of the whole episode population, so a
    finite test half can exceed it a little more often).
    """
    check_number("cal_share", cal_share, 0.0, 1.0, open_low=True, open_high=True)
    check_int("n_splits", n_splits, low=1)
    p = np.asarray(proba, dtype=np.float64).reshape(-1)
    share, inv = episode_losses(cost, episode, loss, levels)
    neg = np.asarray(target).reshape(-1) == 0
    high = (np.asarray(cost, dtype=np.float64).reshape(-1)
            >= (levels or CostLevels()).high_severity)
    o = np.argsort(p, kind="stable")
    p, share, inv, neg, high = p[o], share[o], inv[o], neg[o], high[o]
    n_ep = int(inv.max()) + 1
    n_cal = round(cal_share * n_ep)
    if not 1 <= n_cal < n_ep:
        raise ConfigError(f"cal_share: {cal_share} of {n_ep} episodes leaves no calibration "
                         "or no test episode")
    al = np.asarray(alphas, dtype=np.float64)
    feasible = 1.0 / (n_cal + 1) <= al
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0, 11)))
    keys = ["threshold", "realized_risk", "fpr", "hsr"]
    if delta is not None:
        delta = check_number("delta", delta, 0.0, 1.0, open_low=True, open_high=True)
        keys += ["ltt_threshold", "ltt_realized_risk", "ltt_fpr"]
    out = {k: np.full((n_splits, len(al)), np.nan) for k in keys}
    whole = _Windows(p, share, neg, high)
    for s in range(n_splits if feasible.any() or delta is not None else 0):
        cal_ep = np.zeros(n_ep, dtype=bool)
        cal_ep[rng.permutation(n_ep)[:n_cal]] = True
        cal = cal_ep[inv]
        at = np.flatnonzero(cal)  # by index: a boolean mask of scattered windows is slower
        part = _Windows(p[at], share[at], neg[at], high[at])
        cand, risks = _risk_curve(part.p, part.share, n_cal)
        if feasible.any():
            thr, _ = _crc_sorted(cand, risks, n_cal, list(al[feasible]))
            out["threshold"][s, feasible] = thr
            (out["realized_risk"][s, feasible], out["fpr"][s, feasible],
             out["hsr"][s, feasible]) = whole.test_scores(thr, cal, part, n_ep - n_cal)
        if delta is not None:
            thr, _ = _ltt_sorted(cand, risks, n_cal, list(al), delta)
            out["ltt_threshold"][s] = thr
            out["ltt_realized_risk"][s], out["ltt_fpr"][s], _ = whole.test_scores(
                thr, cal, part, n_ep - n_cal)
    return {**out, "n_calibration_episodes": n_cal,
            "risk_no_alert": float(share.sum() / n_ep)}


# ---------------------------------------------------------------- learn then test

@dataclass(frozen=True)
class LTTThreshold:
    """A Learn-then-Test alert threshold and what it was calibrated on."""

    threshold: float
    alpha: float
    delta: float
    loss: str
    n_calibration_episodes: int
    empirical_risk: float  # mean calibration-episode loss at the threshold
    p_value: float  # of "risk > alpha" at the threshold, <= delta

    def as_dict(self) -> dict[str, float | int | str]:
        return {"method": "ltt", **asdict(self)}


def hb_pvalue(risk: np.ndarray, n: int, alpha: float) -> np.ndarray:
    """The Hoeffding-Bentkus p-value of ``H0: risk > alpha`` for the mean ``risk`` of ``n``
    i.i.d. losses in [0, 1] (Bates et al., 2021): the smaller of Hoeffding's
    ``exp(-n h(min(risk, alpha), alpha))`` and Bentkus's ``e P(Binomial(n, alpha) <=
    ceil(n risk))``, the binomial tail that bounds any [0, 1] loss's.

    >>> round(float(hb_pvalue(np.array([0.0]), 100, 0.05)[0]), 6)  # Hoeffding: 0.95 ** 100
    0.005921
    """
    from scipy.special import bdtr  # the binomial CDF as a ufunc (no distribution object)

    r = np.asarray(risk, dtype=np.float64)
    a = np.minimum(r, alpha)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = (np.where(a > 0, a * np.log(a / alpha), 0.0)
             + (1 - a) * np.log((1 - a) / (1 - alpha)))
    hoeffding = np.exp(-n * h)
    bentkus = np.e * bdtr(np.ceil(n * r - 1e-9), n, alpha)
    return np.minimum(np.minimum(hoeffding, bentkus), 1.0)


def _ltt_sorted(cand: np.ndarray, risks: np.ndarray, n: int, alphas: list[float],
                delta: float) -> tuple[np.ndarray, np.ndarray]:
    """LTT thresholds for several ``alphas`` from :func:`_risk_curve`'s candidates and
    risks of ``n`` calibration episodes: fixed-sequence testing from the most alarms
    (threshold 0, risk 0) towards fewer; the threshold is the last candidate whose null
    and every earlier one's is rejected at level ``delta``. The risk never falls as the
    threshold rises, so the order is fixed before the data and the family-wise error is
    at most ``delta``. Where even the first candidate is not rejected, the threshold is 0
    (alert always)."""
    thr, risk = [], []
    for a in alphas:
        # the p-value never falls as the risk rises, so the rejected candidates are the
        # prefix of those at or under the critical risk (what testing them one by one
        # would reject)
        last = int(np.searchsorted(risks, _critical_risk(n, a, delta), side="right")) - 1
        thr.append(cand[last] if last >= 0 else 0.0)
        risk.append(risks[last] if last >= 0 else 0.0)
    return np.asarray(thr), np.asarray(risk)


@functools.lru_cache(maxsize=256)
def _critical_risk(n: int, alpha: float, delta: float) -> float:
    """The largest mean risk of ``n`` losses that :func:`hb_pvalue` rejects at level
    ``delta`` (-inf if none): Bentkus's term rejects up to ``k_B / n``, ``k_B`` the
    largest count with ``e P(Binomial(n, alpha) <= k_B) <= delta``; Hoeffding's up to
    the risk where ``n KL(r || alpha)`` falls to ``log(1 / delta)`` (found by bisection)."""
    from scipy.special import bdtr

    k = np.arange(n + 1, dtype=np.float64)
    k_b = int((np.e * bdtr(k, n, alpha) <= delta).sum()) - 1  # the CDF rises with k
    bentkus = (k_b + 1e-9) / n if k_b >= 0 else -np.inf
    need = np.log(1.0 / delta) / n

    def kl(r: float) -> float:
        return ((r * np.log(r / alpha) if r > 0 else 0.0)
                + (1 - r) * np.log((1 - r) / (1 - alpha)))

    if kl(0.0) < need:
        return float(bentkus)
    lo, hi = 0.0, alpha  # kl(lo) >= need > kl(hi) = 0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if kl(mid) >= need else (lo, mid)
    return float(max(bentkus, lo))


def ltt_threshold(proba: np.ndarray, cost: np.ndarray, episode: np.ndarray, alpha: float,
                  delta: float = 0.1, loss: str = "missed_cost",
                  levels: CostLevels | None = None) -> LTTThreshold:
    """Learn-then-Test (Angelopoulos, Bates et al., 2021) of the missed consequence cost:
    the largest threshold (fewest alarms) at which, with probability at least
    ``1 - delta`` over the draw of the ``n`` calibration episodes, the risk of a new
    episode is at most ``alpha`` (a high-probability guarantee, where
    :func:`crc_threshold`'s holds in expectation). Episode losses as
    :func:`episode_losses`; the test is :func:`hb_pvalue`.

    >>> p = np.array([0.9, 0.2, 0.8, 0.1, 0.7, 0.05] * 200)
    >>> c = np.array([25.0, 0.0, 5.0, 0.0, 1.0, 0.0] * 200)
    >>> ep = np.repeat(np.arange(400), 3)
    >>> r = ltt_threshold(p, c, ep, alpha=0.05, delta=0.1)
    >>> r.threshold, r.n_calibration_episodes, r.p_value <= 0.1
    (0.8, 400, True)
    """
    a = check_number("calibration.alpha", alpha, 0.0, 1.0, open_low=True, open_high=True)
    d = check_number("calibration.delta", delta, 0.0, 1.0, open_low=True, open_high=True)
    p, share, n = _calibration_losses(proba, cost, episode, loss, levels)
    thr, risk = _ltt_sorted(*_risk_curve(*_sort(p, share), n), n, [a], d)
    return LTTThreshold(float(thr[0]), a, d, loss, n, float(risk[0]),
                        float(hb_pvalue(risk, n, a)[0]))


# ---------------------------------------------------------------- from a config

_SHARE = bounds(0.0, 1.0, open_low=True, open_high=True)


@dataclass(frozen=True)
class NoCalibration:
    """``calibration: none``: the configured ``threshold`` is used as it is."""


@dataclass(frozen=True)
class CRCCalibration:
    """``calibration: crc``: the threshold certified by conformal risk control."""

    alpha: float = field(default=0.01, metadata=_SHARE)  # the missed-cost risk allowed
    loss: str = field(default="missed_cost", metadata=bounds(choices=CRC_LOSSES))
    fraction: float = field(default=0.2, metadata=_SHARE)  # training episodes held out


@dataclass(frozen=True)
class TargetFPRCalibration:
    """``calibration: target_fpr``: the lowest threshold whose FPR on the calibration
    episodes stays at or under the target."""

    target_fpr: float = field(default=0.1, metadata=_SHARE)
    fraction: float = field(default=0.2, metadata=_SHARE)


@dataclass(frozen=True)
class LTTCalibration:
    """``calibration: ltt``: the threshold Learn-then-Test certifies with probability
    ``1 - delta``."""

    alpha: float = field(default=0.01, metadata=_SHARE)  # the missed-cost risk allowed
    delta: float = field(default=0.1, metadata=_SHARE)  # chance the guarantee fails
    loss: str = field(default="missed_cost", metadata=bounds(choices=CRC_LOSSES))
    fraction: float = field(default=0.2, metadata=_SHARE)  # training episodes held out


#: ``calibration.method`` values and the settings each takes.
METHODS = {"none": NoCalibration, "crc": CRCCalibration, "ltt": LTTCalibration,
           "target_fpr": TargetFPRCalibration}


def check_calibration(cfg: dict | None) -> dict:
    """The ``calibration`` config with defaults filled in, or a clear error.

    >>> check_calibration({"method": "crc", "alpha": 0.02})["fraction"]
    0.2
    """
    c = dict(cfg or {"method": "none"})
    method = check_choice("calibration.method", c.pop("method", "none"), METHODS)
    return {"method": method, **asdict(from_mapping(METHODS[method], c, "calibration"))}


def calibrate(cfg: dict, proba: np.ndarray, target: np.ndarray, cost: np.ndarray,
              episode: np.ndarray, levels: CostLevels | None = None) -> dict:
    """The threshold of a checked ``calibration`` config on calibration windows, with
    what it was chosen on (``threshold`` plus the method's record)."""
    if cfg["method"] == "crc":
        return crc_threshold(proba, cost, episode, cfg["alpha"], cfg["loss"],
                             levels).as_dict()
    if cfg["method"] == "ltt":
        return ltt_threshold(proba, cost, episode, cfg["alpha"], cfg["delta"], cfg["loss"],
                             levels).as_dict()
    if cfg["method"] == "target_fpr":
        return {"method": "target_fpr", "target_fpr": cfg["target_fpr"],
                "threshold": threshold_for_fpr(proba, target, cfg["target_fpr"]),
                "n_calibration_episodes": len(np.unique(episode))}
    raise ConfigError(f"calibration.method: {cfg['method']!r} chooses no threshold")
