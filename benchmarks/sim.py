"""The compiled simulator against the plain-NumPy reference on the same episodes."""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

from benchmarks.common import best_time


def run(args: argparse.Namespace) -> dict:
    import numba

    from navfail.sim import SimConfig, reference, simulate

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
    out |= _against_minimal_kernel(cfg, args.repeats)
    return out


def _against_minimal_kernel(cfg, repeats: int) -> dict:
    """``simulate`` (the whole call: inputs, kernel, compaction) against the minimal
    kernel of the same step on the same episodes, both on one thread."""
    import numba

    from benchmarks import sim_reference
    from navfail.sim import simulate, slots
    from navfail.sim.rng import episode_keys, layout_keys

    ids = np.arange(cfg.n_episodes)
    conf = cfg.assign_configurations(0)
    scen = np.stack([cfg.scenario_vector(n) for n in cfg.configuration_names])
    params = np.ascontiguousarray(scen[conf])
    assert params[:, slots.P_N_OBSTACLES].max() <= 64, "the minimal kernel holds 64 obstacles"
    keys = episode_keys(0, ids)
    lkeys = keys if cfg.layouts == "per_episode" else layout_keys(
        cfg.layout_seed, cfg.assign_layouts(0))
    g, angles = cfg.global_vector(), cfg.sensor_angles()
    rows = cfg.n_episodes * cfg.world.max_steps
    out = np.empty((rows, len(sim_reference.FIELDS)), np.float32)
    readings = np.empty((rows, len(angles)), np.float32)
    lengths = np.zeros(cfg.n_episodes, np.int64)

    def minimal():
        return sim_reference.run(keys, lkeys, g, angles, params, out, readings, lengths)

    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        n_steps = minimal()  # compiles (or loads its cache)
        ep = simulate(cfg, 0)
        t_min = best_time(minimal, repeats)
        t_sim = best_time(lambda: simulate(cfg, 0), repeats)
    finally:
        numba.set_num_threads(threads)
    # the same step: the same trajectories
    assert n_steps == ep.n_steps and np.array_equal(lengths, np.diff(ep.offsets)), \
        "minimal kernel and simulator disagree on episode lengths"
    worst = float(np.abs(out[:n_steps, :2] - np.stack([ep.x, ep.y], 1)).max())
    assert worst < 1e-4, f"trajectories differ by up to {worst} m"
    res = {"one_thread_simulate_steps_per_s": ep.n_steps / t_sim,
           "one_thread_minimal_kernel_steps_per_s": n_steps / t_min}
    res["share_of_minimal_kernel"] = t_min / t_sim
    print(f"  1 thread: simulate() {res['one_thread_simulate_steps_per_s']:,.0f} steps/s vs "
          f"the minimal kernel of the same step {res['one_thread_minimal_kernel_steps_per_s']:,.0f}"
          f" steps/s -> {100 * res['share_of_minimal_kernel']:.0f} % of it (target >= 60 %)")
    return res
