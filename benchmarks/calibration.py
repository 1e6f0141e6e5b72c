"""The conformal split check (``navfail.calibration.crc_split_check``) against the
straightforward version of the same computation, on pooled windows of the default size."""

from __future__ import annotations

import argparse
import time

import numpy as np


def _reference(proba, cost, target, episode, alphas, n_splits, delta, loss):
    """Every split's test and calibration windows gathered by boolean masks, and CRC and
    LTT each computing their own risk curve: what the check did before it gathered the
    calibration windows by index (2026-12-24). The same results, byte for byte."""
    from navfail.calibration import (
        CostLevels,
        _crc_sorted,
        _ltt_sorted,
        _risk_curve,
        episode_losses,
    )

    p = np.asarray(proba, dtype=np.float64)
    share, inv = episode_losses(cost, episode, loss, None)
    neg, high = target == 0, cost >= CostLevels().high_severity
    o = np.argsort(p, kind="stable")
    p, share, inv, neg, high = p[o], share[o], inv[o], neg[o], high[o]
    n_ep = int(inv.max()) + 1
    n_cal = round(0.5 * n_ep)
    al = np.asarray(alphas, dtype=np.float64)
    rng = np.random.default_rng(np.random.SeedSequence(0, spawn_key=(0, 11)))
    out = {k: np.full((n_splits, len(al)), np.nan)
           for k in ("threshold", "realized_risk", "fpr", "hsr", "ltt_threshold",
                     "ltt_realized_risk", "ltt_fpr")}
    for s in range(n_splits):
        cal_ep = np.zeros(n_ep, dtype=bool)
        cal_ep[rng.permutation(n_ep)[:n_cal]] = True
        cal = cal_ep[inv]
        pt, st, nt, ht = p[~cal], share[~cal], neg[~cal], high[~cal]
        cum = np.r_[0.0, np.cumsum(st)]
        cneg, chigh = np.r_[0, np.cumsum(nt)], np.r_[0, np.cumsum(ht)]
        for key, thr in (("", _crc_sorted(*_risk_curve(p[cal], share[cal], n_cal), n_cal,
                                          list(al))[0]),
                         ("ltt_", _ltt_sorted(*_risk_curve(p[cal], share[cal], n_cal),
                                              n_cal, list(al), delta)[0])):
            k = np.searchsorted(pt, thr, side="left")
            out[f"{key}threshold"][s] = thr
            out[f"{key}realized_risk"][s] = cum[k] / (n_ep - n_cal)
            out[f"{key}fpr"][s] = (cneg[-1] - cneg[k]) / max(int(cneg[-1]), 1)
            if not key:
                out["hsr"][s] = (chigh[-1] - chigh[k]) / max(int(chigh[-1]), 1)
    return out


def run(args: argparse.Namespace) -> dict:
    from navfail.calibration import crc_split_check

    rng = np.random.default_rng(0)
    n, episodes, splits = 294_000, 2_000, 200  # the default pooled windows and splits
    episode = np.sort(rng.integers(0, episodes, n))
    target = (rng.random(n) < 0.3).astype(np.int64)
    cost = np.where(target == 1, rng.choice([1.0, 5.0, 25.0], n), 0.0)
    proba = np.round(0.3 * target + 0.7 * rng.random(n), 3).astype(np.float32)
    alphas = [0.005, 0.01, 0.02, 0.05]  # every alpha above the floor 1 / (n + 1)
    timings: dict[str, list[float]] = {"navfail": [], "reference": []}
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        ours = crc_split_check(proba, cost, target, episode, alphas, n_splits=splits,
                               delta=0.1)
        timings["navfail"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        ref = _reference(proba, cost, target, episode, alphas, splits, 0.1, "missed_cost")
        timings["reference"].append(time.perf_counter() - t0)
    same = all(np.asarray(ours[k]).tobytes() == ref[k].tobytes() for k in ref)
    best = {k: min(v) for k, v in timings.items()}
    ratio = best["reference"] / best["navfail"]
    print(f"calibration  crc_split_check, {n:,} windows of {episodes:,} episodes, {splits} "
          f"splits, CRC and LTT at {len(alphas)} alphas (best of {args.repeats})")
    print(f"  navfail {best['navfail']:.2f} s | boolean-mask reference "
          f"{best['reference']:.2f} s | ratio {ratio:.2f}x | the same bytes: {same}")
    return {"windows": n, "episodes": episodes, "splits": splits, "seconds": best,
            "speedup": ratio, "same_bytes": same}
