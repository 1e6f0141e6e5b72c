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
    from navfail.sim import SimConfig
    from study import configs_dir
    from study.closed_loop import train_monitor
    from study.closed_loop.lockstep import Policy, run_lockstep
    from tests.oracles.closed_loop_step import TreeStepMonitor, run_condition

    with initialize_config_dir(str(configs_dir()), version_base="1.3"):
        c = compose("closed_loop", overrides=["data.n_episodes=600", "models.mlp.max_epochs=2"])
    data = OmegaConf.to_container(c.data, resolve=True)
    cfg = SimConfig.from_dict(data)
    table = load_table(data, 0, ROOT / ".cache")
    n, ref_n = args.closed_loop_episodes, args.reference_closed_loop_episodes
    out: dict = {"episodes": n, "reference_episodes": ref_n}
    print("closed_loop  (collision-inclusive data, speed x0.3 on alert; both loops best of "
          f"{args.repeats}, the same run)")
    sources = {}
    for name, target in (("mlp", 50.0), ("xgb", 20.0)):
        trained = train_monitor(table, OmegaConf.to_container(c.models[name], resolve=True),
                                "fixed", {}, 0, 0.5, model=name)
        src = sources[name] = trained.make(0.5, f"{name} fixed")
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
    out["family_world"] = _family_world(cfg, n, ref_n, args.repeats, sources["mlp"])
    out["oracle"] = _oracle(cfg, n, args.repeats)
    out["shared_histories"] = _shared(cfg, n, args.repeats, sources)
    return out


def _family_world(cfg, n: int, ref_n: int, repeats: int, src) -> dict:
    """The MLP monitor in a hazard world (a moving disc, 5 % glass, latency and slip: the
    families experiment's F1-F3 at once), lockstep against step by step."""
    import dataclasses

    from navfail.sim.scenarios import Hazards
    from study.closed_loop.lockstep import Policy, run_lockstep
    from tests.oracles.closed_loop_step import run_condition

    world = dataclasses.replace(cfg, hazards=Hazards(
        crossers=(1, 1), crosser_speed=(0.5, 0.8), crosser_radius=(0.2, 0.25),
        glass_share=0.05, latency_s=(0.0, 0.4), traction=(0.4, 1.0)))
    run_lockstep(world, 1, 4, src, Policy())  # compile
    lock_out = run_lockstep(world, 1, n, src, Policy())
    lock_s = best_time(lambda: run_lockstep(world, 1, n, src, Policy()), repeats)
    lock = float((lock_out.steps - 1).sum()) / lock_s
    ref = run_condition(world, 1, ref_n, src.monitor, "scale", 0.3)
    ref_s = best_time(lambda: run_condition(world, 1, ref_n, src.monitor, "scale", 0.3),
                      repeats)
    step = (ref["timesteps"] - ref_n) / ref_s
    same = (lock_out.steps[:ref_n] - 1).sum() == ref["timesteps"] - ref_n
    print(f"  mlp, hazard world (F1-F3 at once): lockstep {lock:>10,.0f} monitored steps/s; "
          f"step by step {step:>9,.0f}; ratio {lock / step:.1f}x; same steps on the shared "
          f"episodes: {bool(same)}")
    return {"lockstep_steps_per_s": lock, "step_by_step_steps_per_s": step,
            "ratio": lock / step, "same_steps": bool(same)}


def _shared(cfg, n: int, repeats: int, sources: dict) -> dict:
    """Many conditions in one run, as the experiment drives them (no monitor, the response
    always on, each monitor at five thresholds), fallback response: the copies of an
    episode simulated and scored once until their commands differ, against every row."""
    from study.closed_loop.lockstep import (
        AlertSource,
        AlwaysOn,
        Condition,
        Policy,
        run_conditions,
    )

    conds = [Condition(AlertSource()), Condition(AlwaysOn())]
    conds += [Condition(src.at(t, f"{name} {t}")) for name, src in sources.items()
              for t in (0.3, 0.5, 0.7, 0.9, 0.97)]

    def drive(share):
        return run_conditions(cfg, 1, n, conds, Policy("fallback"), share_histories=share)

    same = all((a.steps == b.steps).all() and (a.slowed == b.slowed).all()
               for a, b in zip(drive(True), drive(False), strict=True))
    shared_s = best_time(lambda: drive(True), repeats)
    every_s = best_time(lambda: drive(False), repeats)
    print(f"  {len(conds)} conditions, {n} episodes, fallback: histories shared "
          f"{shared_s:.2f} s, every row simulated and scored {every_s:.2f} s, "
          f"{every_s / shared_s:.2f}x; same episodes: {same}")
    return {"conditions": len(conds), "shared_s": shared_s, "every_row_s": every_s,
            "ratio": every_s / shared_s, "same": bool(same)}


def _oracle(cfg, n: int, repeats: int) -> dict:
    """The two oracles (near-miss and collision level) under the fallback response with
    the episodes' rollouts kept, against every rollout simulated afresh each tick."""
    from study.closed_loop.lockstep import (
        Condition,
        OracleMonitor,
        Policy,
        run_conditions,
    )

    class Fresh(OracleMonitor):
        def observe(self, tick):
            tick.venv.forget_lookahead()
            return super().observe(tick)

    def drive(kind):
        return run_conditions(cfg, 1, n, [Condition(kind(50, 2)), Condition(kind(50, 3))],
                              Policy("fallback"))

    same = all((a.steps == b.steps).all() and (a.slowed == b.slowed).all()
               for a, b in zip(drive(OracleMonitor), drive(Fresh), strict=True))
    kept_s = best_time(lambda: drive(OracleMonitor), repeats)
    fresh_s = best_time(lambda: drive(Fresh), repeats)
    print(f"  oracle, 2 levels, {n} episodes, fallback: rollouts kept {kept_s:.2f} s, "
          f"afresh each tick {fresh_s:.2f} s, {fresh_s / kept_s:.1f}x; same episodes: {same}")
    return {"kept_s": kept_s, "fresh_s": fresh_s, "ratio": fresh_s / kept_s,
            "same": bool(same)}
