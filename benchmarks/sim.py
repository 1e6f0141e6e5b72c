"""The compiled simulator against the plain-NumPy reference on the same episodes."""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

from benchmarks.common import best_time


def run(args: argparse.Namespace) -> dict:
    import numba

    from navfail.sim import SimConfig, simulate
    from tests.oracles import sim_reference as reference

    cfg = SimConfig.from_dict({"n_episodes": args.episodes})
    t0 = time.perf_counter()
    ep = simulate(cfg, 0)
    first = time.perf_counter() - t0
    full = best_time(lambda: simulate(cfg, 0), args.repeats)
    n_ref = min(args.reference_episodes, cfg.n_episodes)
    ids = np.arange(n_ref)
    sub = simulate(cfg, 0, ids)
    same = best_time(lambda: simulate(cfg, 0, ids), args.repeats)
    t0 = time.perf_counter()
    ref_steps = sum(len(reference.run_episode(cfg, 0, int(k)).records["x"]) for k in ids)
    ref_time = time.perf_counter() - t0
    assert ref_steps == sub.n_steps, "reference and compiled disagree on episode lengths"
    out = {
        "threads": numba.get_num_threads(),
        "episodes": cfg.n_episodes,
        "timesteps": ep.n_steps,
        "first_call_s": first,
        "compiled_full_s": full,
        "compiled_full_steps_per_s": ep.n_steps / full,
        "same_episodes": n_ref,
        "same_episodes_timesteps": sub.n_steps,
        "compiled_same_steps_per_s": sub.n_steps / same,
        "reference_same_steps_per_s": ref_steps / ref_time,
    }
    out["speedup_same_episodes"] = out["compiled_same_steps_per_s"] / out[
        "reference_same_steps_per_s"]
    out["speedup_full_vs_reference_rate"] = out["compiled_full_steps_per_s"] / out[
        "reference_same_steps_per_s"]
    print(f"sim  ({out['threads']} threads, {platform.processor() or platform.machine()})")
    print(f"  compiled, {cfg.n_episodes} episodes ({ep.n_steps:,} steps): {full:.3f} s "
          f"= {out['compiled_full_steps_per_s']:,.0f} steps/s  (first call incl. "
          f"compile/cache load {first:.2f} s)")
    print(f"  same {n_ref} episodes ({sub.n_steps:,} steps): compiled "
          f"{out['compiled_same_steps_per_s']:,.0f} steps/s vs reference "
          f"{out['reference_same_steps_per_s']:,.0f} steps/s  -> "
          f"{out['speedup_same_episodes']:.0f}x")
    print(f"  full-run rate vs reference rate: {out['speedup_full_vs_reference_rate']:.0f}x")
    return out

