"""The lockstep closed loop against the step-by-step loop, same monitor and episodes."""

from __future__ import annotations

import argparse

from benchmarks.common import ROOT, best_time


def run(args: argparse.Namespace) -> dict:
    """Monitored steps per second with the MLP monitor in the loop: all episodes in lockstep
    with one batched monitor call per tick, against one episode and one call at a time."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from navfail.data.load import load_table
    from navfail.experiments.closed_loop import train_monitor
    from navfail.experiments.closed_loop.lockstep import LearnedMonitor, Policy, run_lockstep
    from navfail.experiments.closed_loop.step_loop import run_condition
    from navfail.sim import SimConfig

    with initialize_config_dir(str(ROOT / "configs"), version_base="1.3"):
        c = compose("closed_loop", overrides=["data.n_episodes=600"])
    data = OmegaConf.to_container(c.data, resolve=True)
    cfg = SimConfig.from_dict(data)
    with initialize_config_dir(str(ROOT / "configs" / "model"), version_base="1.3"):
        model = {**dict(compose("mlp")), "max_epochs": 2}
    table = load_table(data, 0, ROOT / ".cache")
    monitor, *_ = train_monitor(table, model, "fixed", {}, 0, 0.5)
    # torch and numba take turns within a tick, so both may use every core
    n, ref_n = args.closed_loop_episodes, args.reference_closed_loop_episodes
    src = LearnedMonitor(monitor, 0.5, "mlp fixed")
    run_lockstep(cfg, 1, 4, src, Policy())  # compile
    out = run_lockstep(cfg, 1, n, src, Policy())
    # best of --repeats for both sides: one 0.7 s run varies by +-10 % on a shared machine
    lock_s = best_time(lambda: run_lockstep(cfg, 1, n, src, Policy()), args.repeats)
    lock = float((out.steps - 1).sum()) / lock_s
    ref = run_condition(cfg, 1, ref_n, monitor, "scale", 0.3)
    ref_s = best_time(lambda: run_condition(cfg, 1, ref_n, monitor, "scale", 0.3), args.repeats)
    step = (ref["timesteps"] - ref_n) / ref_s
    same = (out.steps[:ref_n] - 1).sum() == ref["timesteps"] - ref_n
    print(f"closed_loop  (MLP monitor in the loop, collision-inclusive data, speed x0.3 on alert)"
          f"\n  lockstep     {n} episodes: {lock:>10,.0f} monitored steps/s ({lock_s:.2f} s, "
          f"best of {args.repeats})"
          f"\n  step by step {ref_n} episodes: {step:>10,.0f} monitored steps/s ({ref_s:.2f} s, "
          f"best of {args.repeats})"
          f"\n  ratio {lock / step:.1f}x (target >= 50x, >= 250,000 steps/s); same steps on "
          f"the shared episodes: {bool(same)}")
    return {"lockstep_steps_per_s": lock, "step_by_step_steps_per_s": step,
            "ratio": lock / step, "episodes": n, "reference_episodes": ref_n,
            "same_steps": bool(same)}
