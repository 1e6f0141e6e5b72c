"""The closed-loop experiment: should a robot run a learned monitor instead of a rule?

Monitors (networks, tree ensembles and the hand rules, all through one path) are
trained on fold 0 of the collision-inclusive dataset of each training seed, with 20 %
of the training episodes held out as calibration episodes; each monitor's operating
points (thresholds for false-alarm budgets, fixed thresholds, and a rule's own limits)
are chosen before any closed-loop episode and frozen. Then every condition drives the
same episodes of an unseen evaluation seed, on the maps the monitors trained on and on
maps none of them saw, in lockstep (:mod:`study.closed_loop.lockstep`):
no monitor, the response always on, the hand rules, the privileged oracle and every
learned monitor at every operating point, under every response policy. A learned
monitor's condition is its recipe (model, weighting, operating point) averaged over its
training seeds, episode by episode. The verdict's rules
(:func:`study.analyses.verdicts.closed_loop_verdict`) are printed before
the first episode runs.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from navfail.calibration import threshold_for_fpr
from navfail.checks import ConfigError, bounds, from_mapping, reject_unknown
from navfail.data.load import load_table
from navfail.features import FeatureExtractor
from navfail.files import atomic_write_bytes, write_csv, write_json, write_text
from navfail.jobs.groups import build
from navfail.models.factory import TREE_TARGETS, estimator_factory, exports_monitor, is_rule
from navfail.monitor.incremental import window_settings
from navfail.monitor.module import script
from navfail.sim import SimConfig
from navfail.training.monitors import monitor_from_fold
from navfail.training.spec import RunSpec
from navfail.weighting import SCHEMES, scheme_params
from study.closed_loop.lockstep import (
    POLICIES,
    AlertSource,
    AlwaysOn,
    Condition,
    LearnedMonitor,
    OracleMonitor,
    Outcome,
    Policy,
    TreeMonitor,
    drive_threads,
    pareto,
    run_conditions_at,
    summarize,
)
from study.closed_loop.verdict import CLOSED_LOOP_RULES, closed_loop_verdict
from study.report.closed_loop import frontier_figure, markdown_table, row_text, verdict_table

COLUMNS = ("name", "kind", "model", "weighting", "point", "threshold", "target_fpr",
           "offline_fpr", "policy", "maps", "max_steps", "episodes", "episodes_in_contact",
           "success_rate", "goal_rate", "extra_time_p50_s", "extra_time_p90_s",
           "slowed_fraction", "mean_time_to_goal_s", "pareto")


@dataclass
class TrainedMonitor:
    """A monitor trained on one seed's fold 0: how to score with it at a threshold, and
    what its operating points are chosen on (calibration episodes) and checked against
    (the fold's test windows)."""

    make: Any  # threshold, name -> AlertSource
    metrics: dict[str, float]
    cal_proba: np.ndarray
    cal_target: np.ndarray
    test_proba: np.ndarray
    test_target: np.ndarray

    def offline_fpr(self, threshold: float) -> float:
        """The false-positive rate on the fold's test windows at ``threshold``."""
        return float(np.mean(self.test_proba[self.test_target == 0] >= threshold))


def _settings(info: dict) -> dict:
    """The window-feature settings of a table (its extractor and window)."""
    return window_settings(FeatureExtractor(**info["feature_config"]), int(info["window"]))


def train_monitor(table, model_cfg: dict, scheme: str, params: dict, seed: int,
                  threshold: float, cal_fraction: float = 0.2, model: str | None = None
                  ) -> TrainedMonitor:
    """A monitor trained on fold 0 (calibration episodes held out): a network or a hand
    rule becomes its scripted monitor, a tree ensemble scores through its library."""
    if not (exports_monitor(model_cfg) or model_cfg.get("_target_") in TREE_TARGETS):
        raise ConfigError("model: the closed loop needs a network (lr, mlp, conv1d), a tree "
                          "ensemble (xgb, rf) or a hand rule (rule_*)")
    name = model or model_cfg.get("arch") or "model"
    spec = RunSpec.build(data="sim", table=table, model=name, model_cfg=model_cfg,
                         scheme=scheme, params=params, cal_fraction=cal_fraction,
                         threshold=threshold, seed=seed)
    res = spec.run_fold(table, 0)
    kind = "rule" if is_rule(model_cfg) else "learned"
    if exports_monitor(model_cfg):
        proto: AlertSource = LearnedMonitor(script(monitor_from_fold(spec, res)), threshold,
                                            name, kind)
    else:
        est, dm = res.extra["estimator"], res.extra["datamodule"]
        proto = TreeMonitor(est, dm.feature_scaler.mean, dm.feature_scaler.std,
                            _settings(table.info), threshold, name)
    # every operating point reads the same probabilities: one batched call a tick
    return TrainedMonitor(proto.at, res.metrics, res.extra["cal_proba"],
                          table.target[res.extra["cal_idx"]], res.proba, res.target)


@dataclass(frozen=True)
class ClosedLoopSettings:
    """The closed loop's own settings (``configs/closed_loop.yaml``), each rule on its
    field; the cross-field rules are :func:`check_config`'s."""

    monitors: tuple[str, ...] = field(default=("lr",), metadata=bounds(min_len=1))
    rules: tuple[str, ...] = field(default=("rule_clearance",), metadata=bounds())
    train_seeds: tuple[int, ...] = field(default=(0,), metadata=bounds(0, min_len=1))
    eval_seed: int = field(default=1, metadata=bounds(0))
    heldout_layout_seed: int | None = field(default=1000,
                                            metadata=bounds(0, optional=True))
    eval_episodes: int = field(default=300, metadata=bounds(1))
    max_steps: int = field(default=1000, metadata=bounds(1))
    sensitivity_max_steps: int | None = field(default=500, metadata=bounds(1, optional=True))
    threshold: float = field(default=0.5, metadata=bounds(0.0, 1.0))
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
    rule_ttcs: tuple[float, ...] = field(default=(2.0,), metadata=bounds(0.0, open_low=True))
    #: 1 any failure, 2 near-miss or collision, 3 collision
    oracle_levels: tuple[int, ...] = field(default=(3,), metadata=bounds(1, 3))
    success_floors: tuple[float, ...] = field(default=(0.8,),
                                              metadata=bounds(0.0, 1.0, min_len=1))
    n_boot: int = field(default=1000, metadata=bounds(100))
    #: threads of the driving (0: this process's share); training keeps its own count
    drive_threads: int = field(default=0, metadata=bounds(0))
    #: episodes written as ROS 2 bags (MCAP) for no monitor and the verdict's chosen pair
    example_episodes: int = field(default=3, metadata=bounds(0))


@dataclass(frozen=True)
class AdaptSettings:
    """On-policy retraining (``adapt.*``): ``rounds`` of collection with the previous
    round's monitor, counterfactual labels and retraining, for one recipe."""

    rounds: int = field(default=0, metadata=bounds(0, 10))
    model: str = "lr"
    weighting: str = field(default="fixed", metadata=bounds(choices=SCHEMES))
    target_fpr: float = field(default=0.05, metadata=bounds(0.0, 1.0))
    policy: str = field(default="fallback", metadata=bounds(choices=POLICIES))
    episodes: int = field(default=200, metadata=bounds(1))
    stride: int = field(default=3, metadata=bounds(1))


def adapt_of(cfg: DictConfig) -> AdaptSettings:
    given = OmegaConf.to_container(cfg.adapt, resolve=True) if "adapt" in cfg else {}
    return from_mapping(AdaptSettings, given, "adapt")


def settings_of(cfg: DictConfig) -> ClosedLoopSettings:
    names = [f.name for f in dataclasses.fields(ClosedLoopSettings)]
    return from_mapping(ClosedLoopSettings, {
        k: OmegaConf.to_container(cfg[k], resolve=True) if OmegaConf.is_config(cfg[k])
        else cfg[k] for k in names if k in cfg}, "")


def check_config(cfg: DictConfig) -> tuple[SimConfig, dict[str, dict]]:
    """Validate a closed-loop config before any work; returns the simulator config and
    the weighting parameters of each scheme."""
    sim_cfg, = build(cfg, "data")
    s = settings_of(cfg)
    if not s.target_fprs and not s.thresholds:
        raise ConfigError("target_fprs, thresholds: both empty, so no monitor would be "
                          "driven; give at least one false-alarm budget or threshold")
    if not policies_of(cfg):
        raise ConfigError("debounce: the graded response runs only with [1, 1] (it has no "
                          "alert state to debounce), so no policy is left; add [1, 1] or "
                          "another response")
    if s.eval_episodes > sim_cfg.n_episodes:
        raise ConfigError(f"eval_episodes: must be in [1, data.n_episodes={sim_cfg.n_episodes}], "
                          f"got {s.eval_episodes}")
    if s.eval_seed in s.train_seeds:
        raise ConfigError(f"eval_seed: must differ from every training seed "
                          f"{list(s.train_seeds)}, so monitors drive unseen episodes")
    if s.heldout_layout_seed is not None and s.heldout_layout_seed == sim_cfg.layout_seed:
        raise ConfigError("heldout_layout_seed: must differ from data.layout_seed, so the "
                          "held-out maps are maps no monitor trained on")
    if s.heldout_layout_seed is not None and sim_cfg.layouts == "per_episode":
        raise ConfigError("heldout_layout_seed: data.layouts is per_episode (every episode "
                          "its own map: all evaluation maps are unseen); set it to null")
    models = OmegaConf.to_container(cfg.models, resolve=True)
    for field_name, names in (("monitors", s.monitors), ("rules", s.rules)):
        for m in names:
            if m not in models:
                raise ConfigError(f"{field_name}: unknown model {m!r}; allowed: "
                                  f"{', '.join(models)}")
            mc = models[m]
            if field_name == "rules" and not is_rule(mc):
                raise ConfigError(f"rules: {m!r} is not a hand rule (model=rule_*)")
            if field_name == "monitors" and (is_rule(mc) or not (
                    exports_monitor(mc) or mc.get("_target_") in TREE_TARGETS)):
                raise ConfigError(f"monitors: {m!r} is not a learned model the loop can run "
                                  "(a network: lr, mlp, conv1d; a tree ensemble: xgb, rf)")
            estimator_factory(mc)  # every setting, before any work
    a = adapt_of(cfg)
    if a.rounds:
        if a.model not in s.monitors:
            raise ConfigError(f"adapt.model: {a.model!r} is not one of the monitors "
                              f"({', '.join(s.monitors)})")
        if a.weighting not in s.weightings:
            raise ConfigError(f"adapt.weighting: {a.weighting!r} is not one of the "
                              f"weightings ({', '.join(s.weightings)})")
        if a.policy == "graded":
            raise ConfigError("adapt.policy: graded has no alert to collect under; allowed: "
                              "scale, stop_rotate, fallback")
        if a.episodes > sim_cfg.n_episodes:
            raise ConfigError(f"adapt.episodes: must be in [1, data.n_episodes="
                              f"{sim_cfg.n_episodes}], got {a.episodes}")
    given = OmegaConf.to_container(cfg.weighting_params, resolve=True) or {}
    reject_unknown("weighting_params", given, list(s.weightings))
    params = {w: dict(given.get(w) or {}) for w in s.weightings}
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


def _sigmoid(z: float) -> float:
    return 1.0 / (1.0 + math.exp(-z))


def rule_points(model_cfg: dict, s: ClosedLoopSettings) -> list[tuple[str, float]]:
    """A rule's own limits (the distance or time grid) as thresholds of its monitor: its
    probability is ``sigmoid(margin)``, so the threshold of limit L is the probability at
    L (alert exactly past L)."""
    rule = estimator_factory(model_cfg)()  # its settings, defaults resolved
    if rule.rule in ("clearance", "clearance_window"):
        return [(f"d={d:g} m", _sigmoid((rule.distance_m - d) / rule.scale_m))
                for d in s.rule_distances]
    if rule.rule == "ttc":
        return [(f"ttc={t:g} s", _sigmoid((rule.ttc_s - t) / rule.scale_s))
                for t in s.rule_ttcs]
    return []


@dataclass
class Recipe:
    """One monitor condition: its label fields and a source per training seed."""

    labels: dict[str, Any]
    sources: list[AlertSource]


def recipes(cfg: DictConfig, s: ClosedLoopSettings, params: dict[str, dict], data: dict
            ) -> tuple[list[Recipe], dict[str, Any]]:
    """Train every monitor on every training seed and freeze its operating points: the
    conditions they make and a record of each monitor."""
    models = OmegaConf.to_container(cfg.models, resolve=True)
    out, record = [], {}
    work = [(m, w) for m in s.monitors for w in s.weightings]
    work += [(r, "none") for r in s.rules]  # a rule trains on nothing: one weighting
    for name, w in work:
        mc = models[name]
        seeds = s.train_seeds[:1] if is_rule(mc) else s.train_seeds  # no fit, no seed
        trained = [train_monitor(load_table(data, seed, cfg.paths.cache_dir), mc, w,
                                 params.get(w, {}), seed, s.threshold, model=name)
                   for seed in seeds]
        points: list[tuple[str, list[float], float | None]] = []
        for f in s.target_fprs:
            points.append((f"FPR {f:g}", [threshold_for_fpr(t.cal_proba, t.cal_target, f)
                                          for t in trained], float(f)))
        if is_rule(mc):
            points += [(lab, [thr] * len(trained), None) for lab, thr in rule_points(mc, s)]
        else:
            points += [(f"t={t:g}", [float(t)] * len(trained), None) for t in s.thresholds]
        record[f"{name}/{w}"] = {
            "seeds": list(seeds),
            "test_auroc": [float(t.metrics["auroc"]) for t in trained],
            "test_hsr": [float(t.metrics["hsr"]) for t in trained]}
        kind = "rule" if is_rule(mc) else "learned"
        for label, thrs, fpr in points:
            offline = [t.offline_fpr(thr) for t, thr in zip(trained, thrs, strict=True)]
            title = name if kind == "rule" else f"{name} {w}"
            out.append(Recipe(
                {"name": f"{title} {label}", "kind": kind, "model": name,
                 "weighting": None if kind == "rule" else w, "point": label,
                 "threshold": float(np.mean(thrs)), "target_fpr": fpr,
                 "offline_fpr": float(np.mean(offline))},
                [t.make(thr, f"{title} {label}") for t, thr in zip(trained, thrs,
                                                                    strict=True)]))
    return out, record


def _baselines(s: ClosedLoopSettings, horizon: int) -> list[Recipe]:
    base = [Recipe({"name": "no monitor", "kind": "none"}, [AlertSource()]),
            Recipe({"name": "response always on", "kind": "always"}, [AlwaysOn()])]
    for level in s.oracle_levels:
        o = OracleMonitor(horizon, int(level))
        base.append(Recipe({"name": o.name, "kind": "oracle"}, [o]))
    return base


def drive(sim_cfg: SimConfig, s: ClosedLoopSettings, all_recipes: list[Recipe],
          policy: Policy, maps: str, limits: Sequence[int]
          ) -> dict[int, tuple[list[dict], list[Outcome]]]:
    """Every recipe under ``policy`` on one map set at each time limit of ``limits``, in
    one lockstep run to the longest (:func:`run_conditions_at`); per limit, a record and
    a (seed-averaged) per-episode outcome per recipe."""
    cfg = _world(sim_cfg, max(limits), s.heldout_layout_seed if maps == "held-out"
                 else None)
    graded = policy.mode == "graded"
    todo = [r for r in all_recipes if not graded or all(x.graded for x in r.sources)]
    # each source holds its own frozen threshold; a recipe's sources are its seeds
    conds = [Condition(src) for r in todo for src in r.sources]
    with drive_threads(threads_of(s)):
        by_limit = run_conditions_at(cfg, s.eval_seed, s.eval_episodes, conds, policy, limits)
    return {limit: _records(sim_cfg, s, todo, outs, policy, maps, limit)
            for limit, outs in by_limit.items()}


def _records(sim_cfg: SimConfig, s: ClosedLoopSettings, todo: list[Recipe],
             outs: list[Outcome], policy: Policy, maps: str, max_steps: int
             ) -> tuple[list[dict], list[Outcome]]:
    per, k = [], 0
    for r in todo:
        per.append(Outcome.mean(outs[k:k + len(r.sources)]))
        k += len(r.sources)
    dt = sim_cfg.world.dt
    base = per[0]  # no monitor comes first
    records = []
    for r, o in zip(todo, per, strict=True):
        rec = {"weighting": None, "model": None, "point": None, "threshold": None,
               "target_fpr": None, "offline_fpr": None, **r.labels, "policy": policy.label,
               "maps": maps, "max_steps": int(max_steps),
               **summarize(o, dt, n_boot=s.n_boot, seed=s.eval_seed,
                           limit_steps=int(max_steps), baseline=base)}
        records.append(rec)
    return records, per


def threads_of(s: ClosedLoopSettings) -> int:
    """The driving's thread count: ``drive_threads``, or (0) the threads this process runs
    on (numba's count: every core for the script, a task's share in the reproduction,
    where the other workers hold the other cores)."""
    import numba

    return s.drive_threads or numba.get_num_threads()


def _world(sim_cfg: SimConfig, max_steps: int, layout_seed: int | None = None) -> SimConfig:
    cfg = dataclasses.replace(sim_cfg, world=dataclasses.replace(sim_cfg.world,
                                                                 max_steps=int(max_steps)))
    return cfg if layout_seed is None else dataclasses.replace(cfg,
                                                               layout_seed=int(layout_seed))


def adapt_rounds(cfg: DictConfig, s: ClosedLoopSettings, a: AdaptSettings,
                 params: dict[str, dict], data: dict, sim_cfg: SimConfig) -> dict | None:
    """Rounds of on-policy retraining (:mod:`study.closed_loop.adapt`) of
    one recipe (``adapt.model`` under ``adapt.weighting`` at ``adapt.target_fpr``, first
    training seed), each round's monitor driven on the evaluation episodes (held-out maps
    when there are any) beside no monitor; None without rounds."""
    if not a.rounds:
        return None
    from study.closed_loop.adapt import add_windows, collect
    from study.closed_loop.anatomy import counterfactual_rates

    mc = OmegaConf.to_container(cfg.models, resolve=True)[a.model]
    seed = s.train_seeds[0]
    table = load_table(data, seed, cfg.paths.cache_dir)
    horizon, window = int(table.info["horizon"]), int(table.info["window"])
    policy = Policy(a.policy, float(s.speed_scale))
    maps = "held-out" if s.heldout_layout_seed is not None else "seen"
    evaluate_on = _world(sim_cfg, s.max_steps, s.heldout_layout_seed)
    collect_on = _world(sim_cfg, s.max_steps)  # the training seed's episodes and maps
    rounds, episodes = [], {}
    for r in range(a.rounds + 1):
        trained = train_monitor(table, mc, a.weighting, params.get(a.weighting, {}), seed,
                                s.threshold, model=a.model)
        thr = threshold_for_fpr(trained.cal_proba, trained.cal_target, a.target_fpr)
        offline = trained.offline_fpr(thr)
        src = trained.make(thr, f"{a.model} {a.weighting} FPR {a.target_fpr:g} round {r}")
        with drive_threads(threads_of(s)):
            (base, out), (cf_base, cf) = counterfactual_rates(
                evaluate_on, s.eval_seed, s.eval_episodes,
                [Condition(AlertSource()), Condition(src)], policy, horizon)
        summ = summarize(out, sim_cfg.world.dt, n_boot=s.n_boot, seed=s.eval_seed,
                         limit_steps=s.max_steps, baseline=base)
        rec = {"round": r, "threshold": thr, "offline_fpr": offline,
               "alert_over_offline_fpr": summ["slowed_fraction"] / max(offline, 1e-9),
               "in_loop_positive_share": cf["positive_share"],
               "no_monitor_positive_share": cf_base["positive_share"],
               "in_loop_fpr": cf["in_loop_fpr"], "in_loop_tpr": cf["in_loop_tpr"],
               "in_loop_fpr_over_offline_fpr": cf["in_loop_fpr"] / max(offline, 1e-9),
               "training_windows": len(table),
               "on_policy_windows": int(table.info.get("on_policy_windows", 0)), **summ}
        rounds.append(rec)
        episodes[f"{r}/contact"] = np.asarray(out.collided, np.float64)
        episodes[f"{r}/success"] = np.asarray(out.reached, np.float64)
        print(f"adapt round {r}: on {summ['slowed_fraction']:.3f} of the time at offline FPR "
              f"{offline:.3f} ({cf['positive_share']:.3f} of the ticks would meet a failure "
              f"without a response; on in {cf['in_loop_fpr']:.3f} of the others and "
              f"{cf['in_loop_tpr']:.3f} of those), contacts "
              f"{summ['episodes_in_contact']:.0f}, success {summ['success_rate']:.3f} "
              f"({len(table):,} training windows)", flush=True)
        if r < a.rounds:
            with drive_threads(threads_of(s)):
                got = collect(collect_on, seed, a.episodes, src, policy, horizon, a.stride,
                              window, int(table.info.get("history", 0)),
                              bool(table.info["feature_config"].get("command", False)))
            table = add_windows(table, got.windows)
    return {"rounds": rounds, "episodes": episodes, "maps": maps,
            "label": f"{a.model} {a.weighting} at FPR {a.target_fpr:g}, {policy.label}, "
                     f"{a.episodes} training-seed episodes a round"}


def chosen_pair(verdict: dict, s: ClosedLoopSettings) -> dict | None:
    """The learned-against-rules comparison the verdict made at its highest compared
    floor on the headline maps at the closed-loop limit (None: no floor compared)."""
    head = next((g for g in verdict["groups"] if g["maps"] == verdict["headline_maps"]
                 and g["max_steps"] == s.max_steps), None)
    return next((f["q1"] for f in reversed(head["floors"]) if f["q1"]), None) if head \
        else None


def _headline(sim_cfg: SimConfig, s: ClosedLoopSettings, verdict: dict,
              all_recipes: list[Recipe], policies: list[Policy]
              ) -> tuple[SimConfig, dict[str, Recipe], dict[str, Policy]]:
    """The world of the verdict's headline maps at the closed-loop limit, and the recipes
    and policies by the names the verdict gives them."""
    cfg = _world(sim_cfg, s.max_steps, s.heldout_layout_seed
                 if verdict["headline_maps"] == "held-out" else None)
    return (cfg, {r.labels["name"]: r for r in all_recipes},
            {p.label: p for p in policies})


def what_each_side_responds_to(sim_cfg: SimConfig, s: ClosedLoopSettings, verdict: dict,
                               all_recipes: list[Recipe], policies: list[Policy],
                               horizon: int) -> list[dict[str, Any]]:
    """For the verdict's chosen pair (each recipe's first training seed) on the headline
    maps, the states each responds in (:mod:`~study.closed_loop.anatomy`):
    what the rule sees that the learned monitor misses."""
    from study.closed_loop.anatomy import responding_states

    pair = chosen_pair(verdict, s)
    if pair is None:
        return []
    cfg, by_name, by_label = _headline(sim_cfg, s, verdict, all_recipes, policies)
    out = []
    for side in ("first", "second"):
        name, label = pair[side], pair[f"{side}_policy"]
        rec = by_name[name]
        got = responding_states(cfg, s.eval_seed, s.eval_episodes, [rec.sources[0]],
                                by_label[label], horizon, threads_of(s))[0]
        out.append({"side": "learned" if side == "first" else "rule", "condition": name,
                    "kind": rec.labels["kind"], "policy": label,
                    "maps": verdict["headline_maps"], **got})
    return out


def write_example_bags(folder: Path, sim_cfg: SimConfig, s: ClosedLoopSettings,
                       verdict: dict, all_recipes: list[Recipe], policies: list[Policy]
                       ) -> list[str]:
    """The first ``example_episodes`` evaluation episodes as ROS 2 bags (MCAP) for no
    monitor and for the pair the verdict chose at its highest compared floor on the
    headline maps (a learned recipe's first training seed); the bags' folders."""
    from study.closed_loop.examples import slug, write_examples

    if not s.example_episodes:
        return []
    pair = chosen_pair(verdict, s)
    chosen = [("no monitor", policies[0].label)]
    if pair is not None:
        chosen += [(pair["first"], pair["first_policy"]), (pair["second"],
                                                           pair["second_policy"])]
    cfg, by_name, by_label = _headline(sim_cfg, s, verdict, all_recipes, policies)
    out = []
    for name, label in chosen:
        bag = write_examples(folder / slug(f"{name}__{label}"), cfg, s.eval_seed,
                             min(s.example_episodes, s.eval_episodes),
                             by_name[name].sources[0], by_label[label])
        out.append(str(bag))
    return out


def run_closed_loop(cfg: DictConfig, out_dir: Path) -> dict[str, Any]:
    """Every condition under every policy, on the same unseen episodes, on seen and
    held-out maps; writes closed_loop.{json,csv,md,png} and the per-episode outcomes."""
    sim_cfg, params = check_config(cfg)
    s = settings_of(cfg)
    policies = policies_of(cfg)
    data = OmegaConf.to_container(cfg.data, resolve=True)
    print("closed loop: the verdict's rules, fixed before the first episode:\n  "
          + "\n  ".join(CLOSED_LOOP_RULES), flush=True)
    t0 = time.perf_counter()
    learned, monitors = recipes(cfg, s, params, data)
    t_train = time.perf_counter() - t0
    horizon = int(data["windows"]["horizon"])
    all_recipes = _baselines(s, horizon) + learned
    runs = [("seen", s.max_steps)]
    if s.heldout_layout_seed is not None:
        runs.append(("held-out", s.max_steps))
    sensitivity = (s.sensitivity_max_steps if s.sensitivity_max_steps not in (None,
                                                                               s.max_steps)
                   else None)
    records: list[dict[str, Any]] = []
    episodes: dict[str, np.ndarray] = {}

    def add(recs: list[dict], per: list[Outcome]) -> None:
        for rec, o in zip(recs, per, strict=True):
            i = len(records)
            rec["id"] = i
            records.append(rec)
            episodes[f"{i}/contact"] = np.asarray(o.collided, np.float64)
            episodes[f"{i}/success"] = np.asarray(o.reached, np.float64)
            print(row_text(rec), flush=True)

    later = None
    for maps, _ in runs:
        for i, p in enumerate(policies):
            # the sensitivity limit: the first response on seen maps (its question is the
            # limit), read off the same drive
            extra = (sensitivity,) if sensitivity is not None and maps == "seen" and i == 0 \
                else ()
            by_limit = drive(sim_cfg, s, all_recipes, p, maps, (s.max_steps, *extra))
            add(*by_limit[s.max_steps])
            if extra:
                later = by_limit[sensitivity]
    if later is not None:
        runs.append(("seen", sensitivity))
        add(*later)
    for maps, limit in runs:  # the oracle is privileged: never on the frontier
        group = [r for r in records if r["maps"] == maps and r["max_steps"] == limit]
        fair = [r for r in group if r["kind"] != "oracle"]
        for rec, on in zip(fair, pareto(fair), strict=True):
            rec["pareto"] = on
        for rec in group:
            rec.setdefault("pareto", False)
    adapt = adapt_rounds(cfg, s, adapt_of(cfg), params, data, sim_cfg)
    verdict = closed_loop_verdict(records, episodes, s, adapt)
    examples = write_example_bags(out_dir / "examples", sim_cfg, s, verdict, all_recipes,
                                  policies)
    responds_to = what_each_side_responds_to(sim_cfg, s, verdict, all_recipes, policies,
                                             horizon)
    for r in responds_to:
        if not r["responding_ticks"]:
            print(f"responds to ({r['side']}, {r['condition']}, {r['policy']}): at no tick",
                  flush=True)
            continue
        print(f"responds to ({r['side']}, {r['condition']}, {r['policy']}): "
              f"{r['responding_ticks']} ticks, no near-miss ahead in "
              f"{r['no_near_miss_ahead']:.3f}, no collision ahead in "
              f"{r['no_collision_ahead']:.3f}, clearance opening in "
              f"{r['clearance_opening']:.3f}, median clearance "
              f"{r['median_clearance_m']:.2f} m", flush=True)
    stored = {
        "records": records, "monitors": monitors, "verdict": verdict,
        "adapt": None if adapt is None else adapt["rounds"], "examples": examples,
        "responds_to": responds_to,
        "settings": dataclasses.asdict(s), "train_seconds": t_train,
        "wall_time_s": time.perf_counter() - t0}
    write_json(out_dir / "closed_loop.json", stored)  # strict JSON: NaN as null
    atomic_write_bytes(out_dir / "closed_loop_episodes.npz", lambda buf: np.savez_compressed(
        buf, **{k.replace("/", "__"): v for k, v in episodes.items()}))
    write_csv(out_dir / "closed_loop.csv", records, COLUMNS)
    main = [r for r in records if r["max_steps"] == s.max_steps]
    write_text(out_dir / "closed_loop.md", markdown_table([r for r in main if r["pareto"]
                                                           or r["kind"] in ("none", "always")])
               + "\n\n## Verdict\n\n" + verdict_table(verdict) + "\n\n## Rules\n\n"
               + "\n".join(f"- {r}" for r in CLOSED_LOOP_RULES) + "\n")
    frontier_figure(main, out_dir / "closed_loop.png")
    return stored


def closed_loop_experiment(cfg: DictConfig, out_dir: Path) -> list[dict[str, Any]]:
    """:func:`run_closed_loop`'s records (one per condition, map set and time limit)."""
    return run_closed_loop(cfg, out_dir)["records"]
