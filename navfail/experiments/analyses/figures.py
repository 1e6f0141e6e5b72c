"""The paper's figures (Figure 1, Figure 2), the safety frontier and the lambda curve.
"""

from __future__ import annotations

from typing import Any

from navfail import paper
from navfail.experiments.analyses.ablation import threshold_moving_metrics
from navfail.experiments.analyses.common import (
    APPROACH,
    CONDITION_NAMES,
    CONDITIONS,
    RULE_SCHEME,
    rule_label,
    rule_names,
)
from navfail.experiments.analyses.context import Context
from navfail.metrics.evaluation import aggregate


def figures(ctx: Context) -> dict[str, Any]:
    """Figure 1, Figure 2, the safety frontier and the lambda curve."""
    from navfail.report import figures as plots

    ctx.fig_dir.mkdir(parents=True, exist_ok=True)
    t, tc = ctx.table("sim"), ctx.table("sim_collision")
    names = []
    ms = ctx.analysis["models"]["models"]
    fig1 = {m: {a: ctx.run("sim", m, s).summary(t) for a, s in APPROACH.items()} for m in ms}
    names.append(plots.figure1(fig1, paper.TABLE1, paper.TABLE2, ctx.fig_dir / "figure1.png"))
    model = ctx.analysis["collision"]["model"]
    fig2 = {c: ctx.run("sim_collision", model, c).summary(tc)
            for c in ("class_balanced", "fixed", "adaptive")}
    names.append(plots.figure2(fig2, paper.TABLE9, ctx.fig_dir / "figure2.png"))
    curves = {}
    for c in ("class_balanced", "fixed", "dynamic", "adaptive"):
        p, idx = ctx.run("sim", "lr", c).pooled()
        curves[CONDITION_NAMES[c]] = plots.sweep(p, t.target[idx], t.cost[idx], ctx.n_folds,
                                                  min_cost=t.levels.high_severity)
    rules = {}
    for name in rule_names(ctx):
        p, idx = ctx.run("sim", name, RULE_SCHEME).pooled()
        rules[rule_label(ctx, name)] = plots.sweep(p, t.target[idx], t.cost[idx], ctx.n_folds,
                                                   min_cost=t.levels.high_severity)
    tm = aggregate(threshold_moving_metrics(ctx, t))
    ours_tm = {k: tm[k]["mean"] for k in ("hsr", "fpr", "missed_cost")}
    names.append(plots.frontier(curves, {CONDITION_NAMES[c]: paper.TABLE4[c] for c in CONDITIONS},
                            ctx.fig_dir / "frontier.png",
                            extra={f"{CONDITION_NAMES['threshold_moving']} (ours)": ours_tm},
                            rules=rules))
    cfg = ctx.analysis["sensitivity"]
    lam = [(float(v), ctx.run("sim", cfg["model"], "fixed", {"lam": float(v)}).summary(t))
           for v in cfg["lambdas"]]
    names.append(plots.lambda_curve(lam, paper.LAMBDA_SWEEP, ctx.fig_dir / "lambda.png"))
    return {"tables": {}, "figures": names, "facts": {}}
