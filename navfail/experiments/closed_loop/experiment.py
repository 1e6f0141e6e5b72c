"""The closed-loop experiment: a frontier of monitors, rules and an oracle.

Monitors are trained on fold 0 of the collision-inclusive dataset (training
seed), with 20 % of the training episodes held out as calibration episodes;
each monitor's operating points (thresholds for false-alarm budgets, and fixed
thresholds such as the paper's 0.5) are chosen on those episodes and frozen.
Then every condition drives the same episodes of an unseen evaluation seed, in
lockstep (:mod:`navfail.experiments.closed_loop.lockstep`): no monitor; a rule that slows
while the clearance is under d; the privileged oracle (an upper bound); every
learned monitor at every operating point; each under every response policy.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from navfail.calibration import threshold_for_fpr
from navfail.checks import ConfigError, bounds, from_mapping, reject_unknown
from navfail.data.load import load_table
from navfail.experiments.analyses.verdicts import frontier_verdict
from navfail.experiments.closed_loop.lockstep import (
    POLICIES,
    AlertSource,
    LearnedMonitor,
    OracleMonitor,
    Policy,
    RuleMonitor,
    pareto,
    run_lockstep,
    summarize,
)
from navfail.experiments.monitors import monitor_from_fold
from navfail.experiments.spec import RunSpec
from navfail.files import write_csv, write_json, write_text
from navfail.models.factory import estimator_factory, is_lightning
from navfail.monitor.module import script
from navfail.report.closed_loop import frontier_figure, markdown_table, row_text
from navfail.sim import SimConfig
from navfail.weighting import SCHEMES, scheme_params

COLUMNS = ("name", "kind", "weighting", "threshold", "target_fpr", "distance", "policy",
           "episodes", "episodes_in_contact", "goal_rate", "mean_time_to_goal_s",
           "slowed_fraction", "near_miss_steps", "pareto")


def train_monitor(table, model_cfg: dict, scheme: str, params: dict, seed: int,
                  threshold: float, cal_fraction: float = 0.2
                  ) -> tuple[torch.jit.ScriptModule, dict, np.ndarray, np.ndarray]:
    """A scripted monitor trained on fold 0 (calibration episodes held out); returns it,
    its test metrics and the calibration probabilities and targets."""
    if not is_lightning(model_cfg):
        raise ConfigError("model: the closed loop needs an exportable model (lr, mlp, conv1d)")
    spec = RunSpec.build(data="sim", table=table, model=model_cfg["arch"],
                         model_cfg=model_cfg, scheme=scheme, params=params,
                         cal_fraction=cal_fraction, threshold=threshold, seed=seed)
    res = spec.run_fold(table, 0)
    return (script(monitor_from_fold(spec, res)), res.metrics, res.extra["cal_proba"],
            table.target[res.extra["cal_idx"]])


@dataclass(frozen=True)
class ClosedLoopSettings:
    """The closed loop's own settings (``configs/closed_loop.yaml``), each rule on its
    field; the cross-field rules are :func:`check_config`'s."""

    seed: int = field(default=0, metadata=bounds(0))
    eval_seed: int = field(default=1, metadata=bounds(0))
    n_episodes: int = field(default=300, metadata=bounds(1))
    threshold: float = field(default=0.5, metadata=bounds(0.0, 1.0))
    # a monitored condition needs a weighting, a response, a debounce setting and an
    # operating point; the rule and oracle baselines are optional
    weightings: tuple[str, ...] = field(default=("fixed",),
                                        metadata=bounds(choices=SCHEMES, min_len=1))
    target_fprs: tuple[float, ...] = field(default=(0.1,), metadata=bounds(0.0, 1.0))
    thresholds: tuple[float, ...] = field(default=(0.5,), metadata=bounds(0.0, 1.0))
    policies: tuple[str, ...] = field(default=("scale",),
                                      metadata=bounds(choices=POLICIES, min_len=1))
    speed_scale: float = field(default=0.3, metadata=bounds(0.0, 1.0))
    debounce: tuple[tuple[int, int], ...] = field(default=((1, 1),),
                                                  metadata=bounds(1, min_len=1))
    rule_distances: tuple[float, ...] = field(default=(0.8,),
                                              metadata=bounds(0.0, open_low=True))
    #: 1 any failure, 2 near-miss or collision, 3 collision
    oracle_levels: tuple[int, ...] = field(default=(1,), metadata=bounds(1, 3))
    goal_tolerance: float = field(default=0.05, metadata=bounds(0.0, 1.0))


def check_config(cfg: DictConfig) -> tuple[SimConfig, dict[str, dict]]:
    """Validate a closed-loop config before any work; returns the simulator config and
    the weighting parameters of each scheme."""
    sim_cfg = SimConfig.from_dict(OmegaConf.to_container(cfg.data, resolve=True))
    names = [f.name for f in dataclasses.fields(ClosedLoopSettings)]
    s = from_mapping(ClosedLoopSettings, {k: OmegaConf.to_container(cfg[k], resolve=True)
                                          if OmegaConf.is_config(cfg[k]) else cfg[k]
                                          for k in names}, "")
    if not s.target_fprs and not s.thresholds:
        raise ConfigError("target_fprs, thresholds: both empty, so no monitor would be "
                          "driven; give at least one false-alarm budget or threshold")
    if not policies_of(cfg):
        raise ConfigError("debounce: the graded response runs only with [1, 1] (it has no "
                          "alert state to debounce), so no policy is left; add [1, 1] or "
                          "another response")
    weightings = list(s.weightings)
    if s.n_episodes > sim_cfg.n_episodes:
        raise ConfigError(f"n_episodes: must be in [1, data.n_episodes={sim_cfg.n_episodes}], "
                         f"got {s.n_episodes}")
    if s.eval_seed == s.seed:
        raise ConfigError("eval_seed: must differ from seed, so monitors drive unseen episodes")
    model_cfg = OmegaConf.to_container(cfg.model, resolve=True)
    if not is_lightning(model_cfg):
        raise ConfigError("model: the closed loop needs an exportable model (lr, mlp, conv1d)")
    estimator_factory(model_cfg)  # network, optimizer and trainer settings, before any work
    given = OmegaConf.to_container(cfg.weighting_params, resolve=True) or {}
    reject_unknown("weighting_params", given, weightings)
    params = {w: dict(given.get(w) or {}) for w in weightings}
    for w, p in params.items():
        scheme_params(w, p, f"weighting_params.{w}")
    return sim_cfg, params


def policies_of(cfg: DictConfig) -> list[Policy]:
    """Every response policy of the config (modes x debounce settings)."""
    out = []
    for mode in cfg.policies:
        for on, off in cfg.debounce:
            if mode == "graded" and (on, off) != (1, 1):
                continue  # graded has no alert state to debounce
            out.append(Policy(str(mode), float(cfg.speed_scale), int(on), int(off)))
    return out


def closed_loop_experiment(cfg: DictConfig, out_dir: Path) -> list[dict[str, Any]]:
    """Every condition (none, rules, oracle, learned monitors at frozen operating points)
    under every policy, on the same unseen episodes; writes closed_loop.{json,csv,md,png}."""
    sim_cfg, params = check_config(cfg)
    policies = policies_of(cfg)
    data = OmegaConf.to_container(cfg.data, resolve=True)
    model_cfg = OmegaConf.to_container(cfg.model, resolve=True)
    table = load_table(data, cfg.seed, cfg.paths.cache_dir)
    dt = sim_cfg.world.dt
    t0 = time.perf_counter()
    records: list[dict[str, Any]] = []

    def add(source, policy: Policy, **labels: Any) -> None:
        out = run_lockstep(sim_cfg, cfg.eval_seed, cfg.n_episodes, source, policy)
        rec = {"name": source.name, "kind": source.kind, "weighting": None, "threshold": None,
               "target_fpr": None, "distance": None, "policy": policy.label, **labels,
               **summarize(out, dt, seed=cfg.eval_seed)}
        records.append(rec)
        print(row_text(rec), flush=True)

    add(AlertSource(), Policy(speed_scale=float(cfg.speed_scale)))
    for p in policies:
        if p.mode == "graded":
            continue
        for d in cfg.rule_distances:
            add(RuleMonitor(float(d)), p, distance=float(d))
        for level in cfg.oracle_levels:
            add(OracleMonitor(int(table.info["horizon"]), int(level)), p)
    monitors = {}
    for w in params:
        mon, m, cal_p, cal_y = train_monitor(table, model_cfg, w, params[w], cfg.seed,
                                             float(cfg.threshold))
        points = [(f"FPR {f:g}", threshold_for_fpr(cal_p, cal_y, float(f)), float(f))
                  for f in cfg.target_fprs]
        points += [(f"t={t:g}", float(t), None) for t in cfg.thresholds]
        monitors[w] = {"test_hsr": m["hsr"], "test_fpr": m["fpr"],
                       "operating_points": [{"label": a, "threshold": b, "target_fpr": c}
                                            for a, b, c in points]}
        for label, thr, fpr in points:
            for p in policies:
                add(LearnedMonitor(mon, thr, f"{w} {label}"), p, weighting=w, threshold=thr,
                    target_fpr=fpr)
    for rec, on in zip(records, pareto(records), strict=True):
        rec["pareto"] = on
    verdict = frontier_verdict(records, float(cfg.goal_tolerance))
    write_json(out_dir / "closed_loop.json", {
        "records": records, "monitors": monitors, "verdict": verdict,
        "eval_seed": cfg.eval_seed, "n_episodes": cfg.n_episodes,
        "wall_time_s": time.perf_counter() - t0})
    write_csv(out_dir / "closed_loop.csv", records, COLUMNS)
    write_text(out_dir / "closed_loop.md", markdown_table([r for r in records if r["pareto"]])
               + "\n\n" + verdict["text"] + "\n")
    frontier_figure(records, out_dir / "closed_loop.png")
    return records
