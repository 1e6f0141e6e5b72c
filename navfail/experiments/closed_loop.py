"""The closed-loop experiment: train one monitor per weighting, drive with each.

Monitors are trained on fold 0 of the collision-inclusive dataset (training
seed), then every condition (no monitor, then one monitor per weighting)
drives the same episodes of an unseen evaluation seed.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf

from navfail.cli import atomic_write, write_csv, write_json, write_text
from navfail.data.load import load_table
from navfail.experiments.crossval import fold_meta, run_fold
from navfail.models.factory import estimator_factory, is_lightning
from navfail.monitor.closed_loop import MODES, run_condition
from navfail.monitor.export import make_monitor
from navfail.sim import SimConfig
from navfail.weighting import SCHEMES, weight_fn_from_config

COLUMNS = ("condition", "collisions", "collision_rate", "near_miss_steps", "goal_rate",
           "mean_time_to_goal_s", "slowed_fraction", "test_hsr", "test_fpr")


def train_monitor(table, model_cfg: dict, scheme: str, params: dict, seed: int,
                  threshold: float) -> tuple[torch.jit.ScriptModule, dict]:
    if not is_lightning(model_cfg):
        raise ValueError("model: the closed loop needs an exportable model (lr, mlp, conv1d)")
    factory, vf = estimator_factory(model_cfg, seed, threshold)
    res = run_fold(table, 0, factory, scheme, params, val_fraction=vf, threshold=threshold,
                   seed=seed)
    est, dm = res.extra["estimator"], res.extra["datamodule"]
    meta = fold_meta(dm) | {"threshold": threshold, "weighting": {"scheme": scheme}}
    monitor = make_monitor(est.module_.net, model_cfg["arch"], meta, threshold)
    return torch.jit.script(monitor), res.metrics


def check_config(cfg: DictConfig) -> tuple[SimConfig, dict[str, dict]]:
    """Validate a closed-loop config before any work; returns the simulator config and
    the weighting parameters of each scheme."""
    sim_cfg = SimConfig.from_dict(OmegaConf.to_container(cfg.data, resolve=True))
    if cfg.mode not in MODES:
        raise ValueError(f"mode: unknown {cfg.mode!r}; allowed: {', '.join(MODES)}")
    if not 0.0 <= cfg.speed_scale <= 1.0:
        raise ValueError(f"speed_scale: must be in [0, 1], got {cfg.speed_scale}")
    weightings = list(cfg.weightings)
    for w in weightings:
        if w not in SCHEMES:
            raise ValueError(f"weightings: unknown {w!r}; allowed: {', '.join(SCHEMES)}")
    if cfg.n_episodes < 1 or cfg.n_episodes > sim_cfg.n_episodes:
        raise ValueError(f"n_episodes: must be in [1, data.n_episodes={sim_cfg.n_episodes}], "
                         f"got {cfg.n_episodes}")
    if cfg.eval_seed == cfg.seed:
        raise ValueError("eval_seed: must differ from seed, so monitors drive unseen episodes")
    if not is_lightning(OmegaConf.to_container(cfg.model, resolve=True)):
        raise ValueError("model: the closed loop needs an exportable model (lr, mlp, conv1d)")
    given = OmegaConf.to_container(cfg.weighting_params, resolve=True) or {}
    unknown = sorted(set(given) - set(weightings))
    if unknown:
        raise ValueError(f"weighting_params.{unknown[0]}: not among the weightings; allowed: "
                         f"{', '.join(weightings)}")
    params = {w: dict(given.get(w) or {}) for w in weightings}
    for w, p in params.items():
        weight_fn_from_config({"scheme": w, "params": p})
    return sim_cfg, params


def closed_loop_experiment(cfg: DictConfig, out_dir: Path) -> list[dict[str, Any]]:
    sim_cfg, params = check_config(cfg)
    weightings = list(params)
    data = OmegaConf.to_container(cfg.data, resolve=True)
    model_cfg = OmegaConf.to_container(cfg.model, resolve=True)
    table = load_table(data, cfg.seed, cfg.paths.cache_dir)
    rows = []
    t0 = time.perf_counter()
    base = run_condition(sim_cfg, cfg.eval_seed, cfg.n_episodes, None, cfg.mode,
                         cfg.speed_scale)
    rows.append({"condition": "no monitor", **base, "test_hsr": float("nan"),
                 "test_fpr": float("nan")})
    print(_row(rows[-1]), flush=True)
    for w in weightings:
        monitor, m = train_monitor(table, model_cfg, w, params[w], cfg.seed, cfg.threshold)
        r = run_condition(sim_cfg, cfg.eval_seed, cfg.n_episodes, monitor, cfg.mode,
                          cfg.speed_scale)
        rows.append({"condition": f"{w} monitor", **r, "test_hsr": m["hsr"],
                     "test_fpr": m["fpr"]})
        print(_row(rows[-1]), flush=True)
    write_json(out_dir / "closed_loop.json", {"rows": rows, "mode": cfg.mode,
                                              "speed_scale": cfg.speed_scale,
                                              "eval_seed": cfg.eval_seed,
                                              "wall_time_s": time.perf_counter() - t0})
    write_csv(out_dir / "closed_loop.csv", rows, COLUMNS)
    write_text(out_dir / "closed_loop.md", markdown_table(rows) + "\n")
    figure(rows, out_dir / "closed_loop.png")
    return rows


def _row(r: dict) -> str:
    return (f"{r['condition']:<24} collisions {r['collisions']:>4}  near-miss steps "
            f"{r['near_miss_steps']:>6}  goal {r['goal_rate']:.2f}  time to goal "
            f"{r['mean_time_to_goal_s']:.1f} s  slowed {r['slowed_fraction']:.2f}")


def markdown_table(rows: list[dict]) -> str:
    head = ("| condition | collisions (rate) | near-miss steps | goal reached | "
            "mean time to goal (s) | time slowed | monitor test HSR / FPR |")
    lines = [head, "|---|---|---|---|---|---|---|"]
    for r in rows:
        mon = ("-" if r["test_hsr"] != r["test_hsr"]
               else f"{r['test_hsr']:.3f} / {r['test_fpr']:.3f}")
        lines.append(f"| {r['condition']} | {r['collisions']} ({r['collision_rate']:.3f}) | "
                     f"{r['near_miss_steps']:,} | {r['goal_rate']:.3f} | "
                     f"{r['mean_time_to_goal_s']:.1f} | {r['slowed_fraction']:.3f} | {mon} |")
    return "\n".join(lines)


def figure(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [r["condition"].replace(" monitor", "") for r in rows]
    panels = (("collisions", "episodes ending in contact"), ("goal_rate", "goal reached"),
              ("mean_time_to_goal_s", "mean time to goal (s)"),
              ("slowed_fraction", "fraction of time slowed"))
    fig, axes = plt.subplots(1, 4, figsize=(14, 3.4), dpi=110)
    for ax, (k, title) in zip(axes, panels, strict=True):
        ax.bar(names, [r[k] for r in rows], color="#4c72b0")
        ax.set_title(title, fontsize=10)
        ax.tick_params(axis="x", rotation=45, labelsize=8)
        ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, format="png"))
    plt.close(fig)
