"""Windows plus the 21 features against a per-window NumPy loop, and the cost of the
command channels with a 5-s history (30 features) against the 21 on the same windows."""

from __future__ import annotations

import argparse
import time

import numpy as np

from benchmarks.common import best_time


def run(args: argparse.Namespace) -> dict:
    import torch

    from navfail.data.simulated import feature_extractor_for, sim_windows
    from navfail.features import extract_features, features_one_window
    from navfail.sim import SimConfig, simulate

    cfg = SimConfig.from_dict({"n_episodes": args.episodes})
    ep = simulate(cfg, 0)
    fx = feature_extractor_for(cfg)  # the pipeline's extractor (clearance channel)
    sim_windows(ep, cfg, 10, 3, 50)  # compile the window kernel before timing

    def pipeline():
        ws = sim_windows(ep, cfg, 10, 3, 50)
        return ws, extract_features(ws.raw, fx)

    t0 = time.perf_counter()
    ws, feats = pipeline()
    t_win_feat = time.perf_counter() - t0
    best = best_time(pipeline, args.repeats)
    n = min(args.baseline_windows, len(ws))
    idx = np.linspace(0, len(ws) - 1, n).astype(np.int64)
    t0 = time.perf_counter()
    base = np.stack([features_one_window(ws.raw[i], clearance=fx.clearance) for i in idx])
    t_base = time.perf_counter() - t0
    err = float(np.abs(base - feats[idx]).max())
    ours_rate = len(ws) / best
    base_rate = n / t_base
    fx_long = feature_extractor_for(cfg, 10, command=True, history=50)

    def extended():
        ws = sim_windows(ep, cfg, 10, 3, 50, command=True, history=50)
        return ws, extract_features(ws.raw, fx_long)

    long_ws, long_feats = extended()
    t_long = best_time(extended, args.repeats)
    same_21 = bool(np.array_equal(long_feats[:, :21], feats))
    del long_ws, long_feats
    out = {"torch_threads": torch.get_num_threads(), "episodes": cfg.n_episodes,
           "timesteps": ep.n_steps, "windows": len(ws), "windows_plus_features_s": best,
           "first_run_s": t_win_feat, "windows_per_s": ours_rate,
           "baseline_windows": n, "baseline_windows_per_s": base_rate,
           "speedup": ours_rate / base_rate,
           "baseline_full_estimate_s": len(ws) / base_rate, "max_abs_diff": err,
           "command_history_s": t_long, "command_history_over_21": t_long / best,
           "command_history_first_21_identical": same_21}
    print(f"features  ({out['torch_threads']} torch threads)")
    print(f"  windows + 21 features, {cfg.n_episodes} episodes ({ep.n_steps:,} steps -> "
          f"{len(ws):,} windows): {best:.2f} s = {ours_rate:,.0f} windows/s")
    print(f"  per-window NumPy loop on {n:,} of them: {base_rate:,.0f} windows/s "
          f"(~{out['baseline_full_estimate_s']:.0f} s for all)  -> {out['speedup']:.0f}x; "
          f"max |diff| {err:.1e}")
    print(f"  with the commands and a 50-step history (30 features): {t_long:.2f} s = "
          f"{t_long / best:.2f}x the 21's; its first 21 identical: {same_21}")
    return out
