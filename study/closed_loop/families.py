"""Where a learned monitor pays: the hazard families, judged with enough episodes to tell.

``python -m study.closed_loop --config-name closed_loop_families`` (and
``python -m study.reproduce analysis=families``). Its rule is fixed before the first
evaluation episode: the ``closed_loop_families`` entry of ``study/claims.yaml`` with
``study/configs/closed_loop_families.yaml``. The steps, per family (C1 today's world,
C2 odometry drift, F1 moving discs, F2 glass, F3 latency and slip, F4 traps;
:class:`navfail.sim.scenarios.Hazards`):

1. **Headroom gate**, before any learned monitor runs: on pilot episodes (their own
   seed and maps), the privileged collision oracle against the best hand rule at its
   best limit. A family where the oracle does not beat the best rule by the gate's
   margin of success is reported as "no headroom".
2. **Training**: each learned model (XGBoost and the MLP under one weighting) on each
   training seed, on the pooled tables of every family, then ``rounds`` rounds of
   on-policy retraining (each family's training-seed episodes driven with the previous
   round's monitor and its response, each visited state labelled counterfactually).
3. **Operating points**, on calibration episodes (their own seed and maps): each
   rule's limit with the best success; each learned model's false-alarm budget with
   the best success among those whose contact rate is no higher than the best rule's.
4. **Evaluation**: every arm at its frozen point on the evaluation episodes (their own
   seed, maps no monitor trained on): per-episode contact, success, steps, path length
   and the share of time responding. The primary pair's in-loop false alarms are
   counted on counterfactually safe ticks, beside a shadow (the same monitor scoring
   the no-monitor drive).

The verdict is not computed here: :mod:`study.closed_loop.families_verdict` judges the
stored records at report time.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from navfail import labels
from navfail.calibration import threshold_for_fpr
from navfail.checks import ConfigError, bounds, from_mapping, reject_unknown
from navfail.data.load import load_table
from navfail.data.table import FeatureTable, concatenate_tables
from navfail.files import atomic_write_bytes, write_json
from navfail.jobs.groups import build
from navfail.models.factory import estimator_factory, is_rule
from navfail.sim import SimConfig
from navfail.sim.scenarios import Hazards
from navfail.weighting import SCHEMES, scheme_params
from study.closed_loop.adapt import add_windows, collect
from study.closed_loop.anatomy import counterfactual_rates
from study.closed_loop.experiment import rule_points, threads_of, train_monitor
from study.closed_loop.fair_rules import FAIR_RULES, fair_rule, limit_label
from study.closed_loop.lockstep import (
    POLICIES,
    AlertSource,
    AlwaysOn,
    Condition,
    OracleMonitor,
    Outcome,
    Policy,
    drive_threads,
    run_conditions,
)

#: The families in report order, and those the verdict judges (the others are controls).
FAMILIES = ("C1", "C2", "F1", "F2", "F3", "F4")
JUDGED = ("F1", "F2", "F3", "F4")
#: What each stored episode record holds.
EPISODE_FIELDS = ("contact", "success", "steps", "path_m", "on_share")


@dataclass(frozen=True)
class FamiliesSettings:
    """The families experiment's settings (``study/configs/closed_loop_families.yaml``)."""

    families: tuple[str, ...] = field(default=FAMILIES, metadata=bounds(choices=FAMILIES,
                                                                        min_len=1))
    learned: tuple[str, ...] = field(default=("xgb", "mlp"), metadata=bounds(min_len=1))
    weighting: str = field(default="fixed", metadata=bounds(choices=SCHEMES))
    rules: tuple[str, ...] = field(default=("rule_clearance",), metadata=bounds(min_len=1))
    train_seeds: tuple[int, ...] = field(default=(0,), metadata=bounds(0, min_len=1))
    train_episodes: int = field(default=300, metadata=bounds(1))
    rounds: int = field(default=2, metadata=bounds(0, 10))
    round_episodes: int = field(default=100, metadata=bounds(1))
    round_stride: int = field(default=3, metadata=bounds(1))
    round_target_fpr: float = field(default=0.05, metadata=bounds(0.0, 1.0))
    pilot_seed: int = field(default=5, metadata=bounds(0))
    pilot_episodes: int = field(default=400, metadata=bounds(1))
    pilot_layout_seed: int = field(default=3000, metadata=bounds(0))
    calibration_seed: int = field(default=4, metadata=bounds(0))
    calibration_episodes: int = field(default=400, metadata=bounds(1))
    calibration_layout_seed: int = field(default=2000, metadata=bounds(0))
    eval_seed: int = field(default=1, metadata=bounds(0))
    eval_episodes: int = field(default=1500, metadata=bounds(1))
    eval_layout_seed: int = field(default=1000, metadata=bounds(0))
    max_steps: int = field(default=1000, metadata=bounds(1))
    policy: str = field(default="fallback", metadata=bounds(choices=POLICIES))
    speed_scale: float = field(default=0.3, metadata=bounds(0.0, 1.0))
    threshold: float = field(default=0.5, metadata=bounds(0.0, 1.0))
    target_fprs: tuple[float, ...] = field(default=(0.05,), metadata=bounds(0.0, 1.0,
                                                                            min_len=1))
    rule_distances: tuple[float, ...] = field(default=(0.8,), metadata=bounds(
        0.0, open_low=True, min_len=1))
    rule_ttcs: tuple[float, ...] = field(default=(2.0,), metadata=bounds(
        0.0, open_low=True, min_len=1))
    rule_progress: tuple[float, ...] = field(default=(1.0,), metadata=bounds(min_len=1))
    oracle_level: int = field(default=3, metadata=bounds(1, 3))
    example_episodes: int = field(default=1, metadata=bounds(0))
    drive_threads: int = field(default=0, metadata=bounds(0))


def settings_of(cfg: DictConfig) -> FamiliesSettings:
    names = [f.name for f in dataclasses.fields(FamiliesSettings)]
    return from_mapping(FamiliesSettings, {
        k: OmegaConf.to_container(cfg[k], resolve=True) if OmegaConf.is_config(cfg[k])
        else cfg[k] for k in names if k in cfg}, "")


def check_config(cfg: DictConfig) -> tuple[SimConfig, dict[str, Hazards], dict]:
    """Validate before any work: the base world, each family's hazards (``hazards.<f>``),
    the arms and the seeds; returns the base world, the hazards and the weighting's
    parameters."""
    s = settings_of(cfg)
    base, = build(cfg, "data")
    given = OmegaConf.to_container(cfg.hazards, resolve=True) or {}
    reject_unknown("hazards", given, FAMILIES)
    hazards = {}
    for f in s.families:
        if f not in given:
            raise ConfigError(f"hazards.{f}: the family's hazards are missing (C1: {{}})")
        try:  # the family's block checked as the world checks it, named as it is set
            hazards[f] = SimConfig.from_dict({"hazards": given[f] or {},
                                              "world": dataclasses.asdict(base.world)},
                                             "@").hazards
        except ConfigError as e:
            raise ConfigError(str(e).replace("@.hazards", f"hazards.{f}")) from None
    seeds = {"train_seeds": set(s.train_seeds), "pilot_seed": {s.pilot_seed},
             "calibration_seed": {s.calibration_seed}, "eval_seed": {s.eval_seed}}
    names = list(seeds)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            if seeds[a] & seeds[b]:
                raise ConfigError(f"{a}, {b}: each part of the experiment drives its own "
                                  f"episodes; they share {sorted(seeds[a] & seeds[b])}")
    maps = [base.layout_seed, s.pilot_layout_seed, s.calibration_layout_seed,
            s.eval_layout_seed]
    if len(set(maps)) < 4:
        raise ConfigError("pilot_layout_seed, calibration_layout_seed, eval_layout_seed: "
                          "must differ from each other and from data.layout_seed (the "
                          f"training maps), got {maps}")
    models = OmegaConf.to_container(cfg.models, resolve=True)
    for m in s.learned:
        if m not in models or is_rule(models[m]):
            raise ConfigError(f"learned: {m!r} is not a learned model of models "
                              f"({', '.join(k for k in models if not is_rule(models[k]))})")
        estimator_factory(models[m])
    allowed = [*(k for k in models if is_rule(models[k])), *FAIR_RULES]
    for r in s.rules:
        if r not in allowed:
            raise ConfigError(f"rules: unknown rule {r!r}; allowed: {', '.join(allowed)}")
    params = dict(OmegaConf.to_container(cfg.weighting_params, resolve=True) or {})
    scheme_params(s.weighting, params, "weighting_params")
    return base, hazards, params


def world(base: SimConfig, hazards: Hazards, max_steps: int, layout_seed: int | None = None,
          n_episodes: int | None = None) -> SimConfig:
    """The base world with a family's hazards, a step limit, maps and a size."""
    w = dataclasses.replace(base.world, max_steps=int(max_steps))
    out = dataclasses.replace(base, hazards=hazards, world=w)
    if layout_seed is not None:
        out = dataclasses.replace(out, layout_seed=int(layout_seed))
    if n_episodes is not None:
        out = dataclasses.replace(out, n_episodes=int(n_episodes))
    return out


def pool_tables(tables: Sequence[FeatureTable]) -> FeatureTable:
    """One training table of several families' tables. No layout ids: the families share
    map seeds, but not maps (F4 adds its traps), so an id would name different maps."""
    return dataclasses.replace(concatenate_tables(
        tables, {**tables[0].info, "pooled": len(tables)}), layout=None)


@dataclass
class Arm:
    """One arm of a family: its label fields and a source per training seed."""

    labels: dict[str, Any]
    sources: list[AlertSource]


def rule_arms(cfg: DictConfig, s: FamiliesSettings, max_range: float,
              table: FeatureTable) -> list[Arm]:
    """Every hand rule at every limit of its grid (one source each); the product's rules
    as scripted monitors fitted on ``table`` (a rule fits nothing: the table gives its
    feature scaler, which the rule reads back exactly, and its window)."""
    models = OmegaConf.to_container(cfg.models, resolve=True)
    out = []
    for name in s.rules:
        if name in FAIR_RULES:
            grid = s.rule_ttcs if name == "rule_ttc_beams" else s.rule_progress
            proto = fair_rule(name, max_range=max_range) if name == "rule_ttc_beams" \
                else fair_rule(name)
            for lim in grid:
                label = limit_label(name, lim)
                out.append(Arm({"arm": name, "kind": "rule", "point": label, "limit": lim},
                               [proto.at(proto.threshold_for(lim), f"{name} {label}")]))
            continue
        mc = models[name]
        rule = train_monitor(table, mc, "none", {}, 0, 0.5, model=name).make(0.5, name)
        for label, thr in rule_points(mc, s):
            out.append(Arm({"arm": name, "kind": "rule", "point": label,
                            "limit": float(label.split("=")[1].split()[0])},
                           [rule.at(thr, f"{name} {label}")]))
    return out


def baseline_arms(s: FamiliesSettings, horizon: int) -> list[Arm]:
    o = OracleMonitor(horizon, s.oracle_level)
    return [Arm({"arm": "no monitor", "kind": "none"}, [AlertSource()]),
            Arm({"arm": "response always on", "kind": "always"}, [AlwaysOn()]),
            Arm({"arm": "oracle", "kind": "oracle", "point": o.name}, [o])]


def drive_arms(cfg_world: SimConfig, seed: int, n: int, arms: list[Arm], policy: Policy,
               s: FamiliesSettings) -> list[Outcome]:
    """Every arm on episodes ``0 .. n-1`` of ``(cfg_world, seed)``; a seed-averaged
    outcome per arm (and each seed's outcome in ``arm.labels['per_seed']``)."""
    conds = [Condition(src) for a in arms for src in a.sources]
    with drive_threads(threads_of(s)):
        outs = run_conditions(cfg_world, seed, n, conds, policy)
    per, k = [], 0
    for a in arms:
        mine = outs[k:k + len(a.sources)]
        a.labels["per_seed"] = mine
        per.append(Outcome.mean(mine))
        k += len(a.sources)
    return per


def rates(o: Outcome) -> dict[str, float]:
    return {"contact_rate": float(np.mean(o.collided)),
            "success_rate": float(np.mean(o.reached))}


def best(cands: list[tuple[Arm, Outcome]]) -> tuple[Arm, Outcome] | None:
    """The candidate with the highest success; ties: fewer contacts, then grid order."""
    if not cands:
        return None
    return max(cands, key=lambda c: (float(np.mean(c[1].reached)),
                                     -float(np.mean(c[1].collided))))


def episode_record(o: Outcome, dt: float) -> dict[str, np.ndarray]:
    moves = np.maximum(np.asarray(o.steps, np.float64) - 1.0, 1.0)
    return {"contact": np.asarray(o.collided, np.float64),
            "success": np.asarray(o.reached, np.float64),
            "steps": np.asarray(o.steps, np.float64),
            "path_m": np.asarray(o.path_m, np.float64),
            "on_share": np.asarray(o.slowed, np.float64) / moves}


def run_families(cfg: DictConfig, out_dir: Path) -> dict[str, Any]:
    """The whole experiment; writes ``families.json`` and ``families_episodes.npz`` (every
    arm's per-episode records, per family) and returns what ``families.json`` holds."""
    base, hazards, params = check_config(cfg)
    s = settings_of(cfg)
    data = OmegaConf.to_container(cfg.data, resolve=True)
    horizon, window = int(data["windows"]["horizon"]), int(data["windows"]["window"])
    history = int(data["windows"].get("history", 0))
    command = bool(data["windows"].get("command", False))
    policy = Policy(s.policy, float(s.speed_scale))
    dt = float(base.world.dt)
    models = OmegaConf.to_container(cfg.models, resolve=True)
    t0 = time.perf_counter()
    timings: dict[str, float] = {}
    pooled = {}  # each training seed's pooled family tables
    for seed in s.train_seeds:
        pooled[seed] = pool_tables([load_table(
            data | {"hazards": dataclasses.asdict(hazards[f]), "n_episodes": s.train_episodes},
            seed, cfg.paths.cache_dir) for f in s.families])
    timings["tables_s"] = time.perf_counter() - t0
    rules = rule_arms(cfg, s, float(base.sensors.max_range), pooled[s.train_seeds[0]])

    # 1. the headroom gate: no learned monitor has run yet
    gate = {}
    for f in s.families:
        w = world(base, hazards[f], s.max_steps, s.pilot_layout_seed, s.pilot_episodes)
        arms = baseline_arms(s, horizon) + [dataclasses.replace(a, labels=dict(a.labels))
                                            for a in rules]
        outs = drive_arms(w, s.pilot_seed, s.pilot_episodes, arms, policy, s)
        oracle = outs[2]
        chosen = best(list(zip(arms[3:], outs[3:], strict=True)))
        br_arm, br = chosen
        gain = float(np.mean(oracle.reached) - np.mean(br.reached))
        disc = float(np.mean(np.asarray(oracle.reached) != np.asarray(br.reached)))
        gate[f] = {"oracle_success": float(np.mean(oracle.reached)),
                   "best_rule": f"{br_arm.labels['arm']} {br_arm.labels['point']}",
                   "best_rule_success": float(np.mean(br.reached)),
                   "no_monitor_success": float(np.mean(outs[0].reached)),
                   "no_monitor_contact": float(np.mean(outs[0].collided)),
                   "gain": gain, "discordance": disc, "episodes": s.pilot_episodes}
        print(f"[families] {f} pilot: no monitor success {gate[f]['no_monitor_success']:.3f} "
              f"contact {gate[f]['no_monitor_contact']:.3f}; oracle "
              f"{gate[f]['oracle_success']:.3f} against {gate[f]['best_rule']} "
              f"{gate[f]['best_rule_success']:.3f} (gain {gain:+.3f})", flush=True)
    timings["pilot_s"] = time.perf_counter() - t0

    # 2. training on the pooled family tables, then on-policy rounds
    t1 = time.perf_counter()
    trained: dict[str, list] = {m: [] for m in s.learned}
    offline: dict[str, list[dict]] = {m: [] for m in s.learned}
    for seed in s.train_seeds:
        for m in s.learned:
            table = pooled[seed]
            for r in range(s.rounds + 1):
                tm = train_monitor(table, models[m], s.weighting, params, seed, s.threshold,
                                   model=m)
                if r == s.rounds:
                    break
                thr = threshold_for_fpr(tm.cal_proba, tm.cal_target, s.round_target_fpr)
                src = tm.make(thr, f"{m} round {r}")
                for f in s.families:
                    w = world(base, hazards[f], s.max_steps, None, s.train_episodes)
                    with drive_threads(threads_of(s)):
                        got = collect(w, seed, min(s.round_episodes, s.train_episodes), src,
                                      policy, horizon, s.round_stride, window, history,
                                      command)
                    table = add_windows(table, got.windows)
            trained[m].append(tm)
            offline[m].append({"seed": seed, "windows": len(table),
                               "on_policy_windows": int(table.info.get("on_policy_windows",
                                                                       0)),
                               **{k: float(tm.metrics[k]) for k in ("auroc", "hsr", "fpr")
                                  if k in tm.metrics}})
            print(f"[families] {m} seed {seed}: {len(table):,} windows after {s.rounds} "
                  f"round(s), test AUROC {tm.metrics.get('auroc', float('nan')):.3f}, HSR "
                  f"{tm.metrics.get('hsr', float('nan')):.3f}", flush=True)
    timings["train_s"] = time.perf_counter() - t1

    def learned_arms() -> list[Arm]:
        out = []
        for m in s.learned:
            for fpr in s.target_fprs:
                thrs = [threshold_for_fpr(t.cal_proba, t.cal_target, fpr) for t in trained[m]]
                out.append(Arm({"arm": f"{m} {s.weighting}", "kind": "learned", "model": m,
                                "point": f"FPR {fpr:g}", "target_fpr": fpr,
                                "thresholds": thrs,
                                "offline_fpr": float(np.mean([t.offline_fpr(x) for t, x in
                                                              zip(trained[m], thrs,
                                                                  strict=True)]))},
                               [t.make(x, f"{m} FPR {fpr:g} seed {sd}") for t, x, sd in
                                zip(trained[m], thrs, s.train_seeds, strict=True)]))
        return out

    # 3. operating points on calibration episodes; 4. the evaluation
    results: dict[str, Any] = {}
    episodes: dict[str, np.ndarray] = {}
    t2 = time.perf_counter()
    for f in s.families:
        w = world(base, hazards[f], s.max_steps, s.calibration_layout_seed,
                  s.calibration_episodes)
        cands = [dataclasses.replace(a, labels=dict(a.labels)) for a in rules] + \
            learned_arms()
        outs = drive_arms(w, s.calibration_seed, s.calibration_episodes, cands, policy, s)
        cal = [{**{k: v for k, v in a.labels.items() if k != "per_seed"}, **rates(o)}
               for a, o in zip(cands, outs, strict=True)]
        by_rule = {}
        for name in s.rules:
            mine = [(a, o) for a, o in zip(cands, outs, strict=True)
                    if a.labels["arm"] == name]
            by_rule[name] = best(mine)
        best_rule = best(list(by_rule.values()))
        rule_contact = float(np.mean(best_rule[1].collided))
        by_model = {}
        for m in s.learned:
            mine = [(a, o) for a, o in zip(cands, outs, strict=True)
                    if a.labels.get("model") == m]
            ok = [(a, o) for a, o in mine if float(np.mean(o.collided)) <= rule_contact]
            pick = best(ok) or min(mine, key=lambda c: float(np.mean(c[1].collided)))
            pick[0].labels["eligible"] = bool(ok)
            by_model[m] = pick
        best_learned = best([c for c in by_model.values() if c[0].labels["eligible"]]) or \
            best(list(by_model.values()))
        chosen_rules = [a for a, _ in by_rule.values()]
        chosen_learned = [a for a, _ in by_model.values()]
        w_eval = world(base, hazards[f], s.max_steps, s.eval_layout_seed, s.eval_episodes)
        arms = baseline_arms(s, horizon) + [dataclasses.replace(a, labels=dict(a.labels))
                                            for a in chosen_rules + chosen_learned]
        outs = drive_arms(w_eval, s.eval_seed, s.eval_episodes, arms, policy, s)
        records = []
        for i, (a, o) in enumerate(zip(arms, outs, strict=True)):
            lab = {k: v for k, v in a.labels.items() if k != "per_seed"}
            rec = {"id": i, **lab, **rates(o)}
            for k, v in episode_record(o, dt).items():
                episodes[f"{f}__{i}__{k}"] = v
                rec[f"mean_{k}"] = float(np.mean(v))
            for j, so in enumerate(a.labels["per_seed"]):
                for k, v in episode_record(so, dt).items():
                    if len(a.labels["per_seed"]) > 1:
                        episodes[f"{f}__{i}__seed{j}__{k}"] = v
            records.append(rec)
        primary = {"rule": f"{best_rule[0].labels['arm']} {best_rule[0].labels['point']}",
                   "learned": f"{best_learned[0].labels['arm']} "
                              f"{best_learned[0].labels['point']}",
                   "learned_eligible": bool(best_learned[0].labels["eligible"])}
        ids = {f"{r['arm']} {r.get('point')}": r["id"] for r in records}
        primary["rule_id"], primary["learned_id"] = ids[primary["rule"]], \
            ids[primary["learned"]]
        # in-loop false alarms of the primary learned arm (its first seed), beside a shadow
        src = arms[primary["learned_id"]].sources[0]
        with drive_threads(threads_of(s)):
            _, (in_loop,) = counterfactual_rates(w_eval, s.eval_seed, s.eval_episodes,
                                                 [Condition(src)], policy, horizon,
                                                 labels.NEAR_MISS)
            _, (shadow,) = counterfactual_rates(w_eval, s.eval_seed, s.eval_episodes,
                                                [Condition(src)], Policy("scale", 1.0),
                                                horizon, labels.NEAR_MISS, alerts=True)
        primary["in_loop_fpr"], primary["shadow_fpr"] = in_loop["in_loop_fpr"], \
            shadow["in_loop_fpr"]
        results[f] = {"hazards": dataclasses.asdict(hazards[f]), "gate": gate[f],
                      "calibration": cal, "records": records, "primary": primary,
                      "rule_contact_calibration": rule_contact}
        print(f"[families] {f}: {primary['learned']} success "
              f"{records[primary['learned_id']]['success_rate']:.3f} contact "
              f"{records[primary['learned_id']]['contact_rate']:.3f} against "
              f"{primary['rule']} {records[primary['rule_id']]['success_rate']:.3f} / "
              f"{records[primary['rule_id']]['contact_rate']:.3f} "
              f"(in-loop FPR {primary['in_loop_fpr']:.3f}, shadow "
              f"{primary['shadow_fpr']:.3f})", flush=True)
    timings["calibrate_and_evaluate_s"] = time.perf_counter() - t2
    examples = write_family_examples(out_dir / "examples", base, hazards, s, results, rules,
                                     learned_arms(), policy)
    timings["wall_s"] = time.perf_counter() - t0
    stored = {"families": results, "offline": offline, "settings": dataclasses.asdict(s),
              "dt": dt,
              "timings": timings, "examples": examples}
    # the episodes first, atomically: families.json, written last, says the run is whole
    atomic_write_bytes(out_dir / "families_episodes.npz",
                       lambda buf: np.savez_compressed(buf, **episodes))
    write_json(out_dir / "families.json", stored)
    return stored


def write_family_examples(folder: Path, base: SimConfig, hazards: dict[str, Hazards],
                          s: FamiliesSettings, results: dict, rules: list[Arm],
                          learned: list[Arm], policy: Policy) -> list[str]:
    """The first ``example_episodes`` evaluation episodes of each family as ROS 2 bags
    (MCAP) under no monitor, the primary rule and the primary learned arm (its first
    seed), with the obstacles (moving discs and glass marked) on ``/navfail/obstacles``."""
    from study.closed_loop.examples import slug, write_examples

    if not s.example_episodes:
        return []
    out = []
    by_name = {f"{a.labels['arm']} {a.labels['point']}": a for a in rules + learned}
    for f, res in results.items():
        w = world(base, hazards[f], s.max_steps, s.eval_layout_seed, s.eval_episodes)
        chosen = [("no monitor", AlertSource())]
        for side in ("rule", "learned"):
            name = res["primary"][side]
            chosen.append((name, by_name[name].sources[0]))
        for name, src in chosen:
            bag = write_examples(folder / f / slug(name), w, s.eval_seed,
                                 min(s.example_episodes, s.eval_episodes), src, policy,
                                 obstacles=True)
            out.append(str(bag))
    return out
