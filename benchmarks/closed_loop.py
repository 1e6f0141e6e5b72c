"""The lockstep closed loop against the step-by-step loop, same monitor and episodes: the
MLP (a scripted monitor) and XGBoost (a tree ensemble through its library)."""

from __future__ import annotations

import argparse

from benchmarks.common import ROOT, best_time


def run(args: argparse.Namespace) -> dict:
    """Monitored steps per second with a monitor in the loop: all episodes in lockstep with
    one batched monitor call per tick, against one episode and one call at a time."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from navfail.data.load import load_table
    from navfail.experiments.closed_loop import train_monitor
    from navfail.experiments.closed_loop.lockstep import Policy, run_lockstep
    from navfail.experiments.closed_loop.step_loop import TreeStepMonitor, run_condition
    from navfail.sim import SimConfig

    with initialize_config_dir(str(ROOT / "configs"), version_base="1.3"):
        c = compose("closed_loop", overrides=["data.n_episodes=600", "models.mlp.max_epochs=2"])
    data = OmegaConf.to_container(c.data, resolve=True)
    cfg = SimConfig.from_dict(data)
    table = load_table(data, 0, ROOT / ".cache")
    n, ref_n = args.closed_loop_episodes, args.reference_closed_loop_episodes
    out: dict = {"episodes": n, "reference_episodes": ref_n}
    print("closed_loop  (collision-inclusive data, speed x0.3 on alert; both loops best of "
          f"{args.repeats}, the same run)")
    for name, target in (("mlp", 50.0), ("xgb", 20.0)):
        trained = train_monitor(table, OmegaConf.to_container(c.models[name], resolve=True),
                                "fixed", {}, 0, 0.5, model=name)
        src = trained.make(0.5, f"{name} fixed")
        step_monitor = src.monitor if name == "mlp" else TreeStepMonitor(src)
        run_lockstep(cfg, 1, 4, src, Policy())  # compile
        lock_out = run_lockstep(cfg, 1, n, src, Policy())
        # best of --repeats for both sides: one 0.7 s run varies by +-10 % on a shared machine
        lock_s = best_time(lambda src=src: run_lockstep(cfg, 1, n, src, Policy()),
                           args.repeats)
        lock = float((lock_out.steps - 1).sum()) / lock_s
        ref = run_condition(cfg, 1, ref_n, step_monitor, "scale", 0.3)
        ref_s = best_time(lambda m=step_monitor: run_condition(cfg, 1, ref_n, m, "scale", 0.3),
                          args.repeats)
        step = (ref["timesteps"] - ref_n) / ref_s
        same = (lock_out.steps[:ref_n] - 1).sum() == ref["timesteps"] - ref_n
        print(f"  {name}: lockstep {n} episodes {lock:>10,.0f} monitored steps/s ({lock_s:.2f} "
              f"s); step by step {ref_n} episodes {step:>9,.0f} steps/s ({ref_s:.2f} s); "
              f"ratio {lock / step:.1f}x (target >= {target:g}x); same steps on the shared "
              f"episodes: {bool(same)}")
        out[name] = {"lockstep_steps_per_s": lock, "step_by_step_steps_per_s": step,
                     "ratio": lock / step, "same_steps": bool(same)}
    return out
