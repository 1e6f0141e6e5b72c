"""The paper's figures (Figure 1, Figure 2), the safety frontier and the lambda curve.
"""

from __future__ import annotations

from typing import Any

from navfail.metrics.evaluation import aggregate
from navfail.training.spec import RunSpec
from study import paper
from study.analyses.ablation import nested_spec, threshold_moving_metrics
from study.analyses.common import (
    APPROACH,
    CONDITION_NAMES,
    CONDITIONS,
    RULE_SCHEME,
    STANDARD,
    rule_label,
    rule_names,
    rule_specs,
)
from study.analyses.context import Context
from study.analyses.performance import latency_runs


def figures_runs(ctx: Context) -> list[RunSpec]:
    """What :func:`figures` reads: the models of Figure 1, the collision model of
    Figure 2, the LR conditions and the rules of the frontier, and the lambda sweep."""
    model, cfg = ctx.analysis["collision"]["model"], ctx.analysis["sensitivity"]
    return [*latency_runs(ctx),
            *(ctx.spec("sim_collision", model, c)
              for c in ("class_balanced", "fixed", "adaptive")),
            *(ctx.spec("sim", "lr", c) for c in ("class_balanced", "fixed", "dynamic",
                                                 "adaptive")),
            *rule_specs(ctx, "sim"),
            *(ctx.spec("sim", cfg["model"], "fixed", {"lam": float(v)})
              for v in cfg["lambdas"]),
            nested_spec(ctx, STANDARD)]


def figures(ctx: Context) -> dict[str, Any]:
    """Figure 1, Figure 2, the safety frontier and the lambda curve."""
    from study.report import figures as plots

    t, tc = ctx.table("sim"), ctx.table("sim_collision")
    ms = ctx.analysis["models"]["models"]
    model = ctx.analysis["collision"]["model"]
    cfg = ctx.analysis["sensitivity"]
    runs1 = {m: {a: ctx.run("sim", m, s) for a, s in APPROACH.items()} for m in ms}
    runs2 = {c: ctx.run("sim_collision", model, c)
             for c in ("class_balanced", "fixed", "adaptive")}
    lr_runs = {c: ctx.run("sim", "lr", c) for c in ("class_balanced", "fixed", "dynamic",
                                                    "adaptive")}
    rule_runs = {name: ctx.run("sim", name, RULE_SCHEME) for name in rule_names(ctx)}
    lam_runs = [(float(v), ctx.run("sim", cfg["model"], "fixed", {"lam": float(v)}))
                for v in cfg["lambdas"]]
    tm = aggregate(threshold_moving_metrics(ctx, t))
    names: list[str] = []
    ctx.fig_dir.mkdir(parents=True, exist_ok=True)
    fig1 = {m: {a: r.summary(t) for a, r in by.items()} for m, by in runs1.items()}
    names.append(plots.figure1(fig1, paper.TABLE1, paper.TABLE2, ctx.fig_dir / "figure1.png"))
    fig2 = {c: r.summary(tc) for c, r in runs2.items()}
    names.append(plots.figure2(fig2, paper.TABLE9, ctx.fig_dir / "figure2.png"))
    curves = {}
    for c, r in lr_runs.items():
        p, idx = r.pooled()
        curves[CONDITION_NAMES[c]] = plots.sweep(p, t.target[idx], t.cost[idx], ctx.n_folds,
                                                  min_cost=t.levels.high_severity)
    rules = {}
    for name, r in rule_runs.items():
        p, idx = r.pooled()
        rules[rule_label(ctx, name)] = plots.sweep(p, t.target[idx], t.cost[idx], ctx.n_folds,
                                                   min_cost=t.levels.high_severity)
    ours_tm = {k: tm[k]["mean"] for k in ("hsr", "fpr", "missed_cost")}
    names.append(plots.frontier(curves, {CONDITION_NAMES[c]: paper.TABLE4[c] for c in CONDITIONS},
                            ctx.fig_dir / "frontier.png",
                            extra={f"{CONDITION_NAMES['threshold_moving']} (ours)": ours_tm},
                            rules=rules))
    lam = [(v, r.summary(t)) for v, r in lam_runs]
    names.append(plots.lambda_curve(lam, paper.LAMBDA_SWEEP, ctx.fig_dir / "lambda.png"))
    return {"tables": {}, "figures": names, "facts": {}}
