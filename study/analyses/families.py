"""Beyond the paper: where a learned monitor pays, the hazard families
(:mod:`study.closed_loop.families`), judged from the stored records
(:mod:`study.closed_loop.families_verdict`). ``python -m study.reproduce
analysis=families``; not part of ``analysis=all`` at the default size (its own budget of
about 20 minutes; ``optional_analyses``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from navfail.report.figures import save_png
from study.analyses.context import Context
from study.analyses.tables import cell, row, table

VERDICT_METRICS = ["learned_success", "rule_success", "success_diff", "success_lo",
                   "success_hi", "contact_diff", "contact_lo", "contact_hi", "mcnemar_b",
                   "mcnemar_c", "p_holm", "time_diff_s", "time_lo", "time_hi", "power",
                   "gate_gain", "offline_hsr", "in_loop_fpr", "shadow_fpr"]
ARM_METRICS = ["success_rate", "contact_rate", "mean_steps", "mean_path_m", "mean_on_share",
               "offline_fpr"]


def families_config(cfg: dict[str, Any]) -> DictConfig:
    """The ``--config-name closed_loop_families`` config the reproduction runs: the
    settings of ``study/configs/closed_loop_families.yaml`` with ``analyses.families`` on
    top, the reproduction's collision-inclusive data and models."""
    base = OmegaConf.to_container(OmegaConf.load(
        Path(cfg["paths"]["root_dir"]) / "study" / "configs" / "closed_loop_families.yaml"),
        resolve=False)
    for k in ("defaults", "task_name", "hydra"):
        base.pop(k, None)
    over = dict(cfg["analyses"].get("families") or {})
    data = OmegaConf.merge(cfg["data"]["sim_collision"], base.pop("data", {}),
                           over.pop("data", {}))
    return OmegaConf.create({**base, "data": OmegaConf.to_container(data), "models":
                             cfg["models"], "paths": cfg["paths"], **over})


def families(ctx: Context) -> dict[str, Any]:
    from study.closed_loop.families import run_families
    from study.closed_loop.families_verdict import judge

    cfg = families_config(ctx.cfg)
    out = ctx.fig_dir / "families"
    out.mkdir(parents=True, exist_ok=True)
    stored = run_families(cfg, out)
    with np.load(out / "families_episodes.npz") as z:
        episodes = dict(z)
    verdict = judge(stored, episodes)
    figure(stored, ctx.fig_dir / "families.png")
    vrows = [row({"family": r["family"], "learned": r["learned"], "rule": r["rule"],
                  "outcome": r["outcome"]}, {
        "learned_success": cell(r["learned_success"]), "rule_success": cell(r["rule_success"]),
        "success_diff": cell(r["success_diff"][0]), "success_lo": cell(r["success_diff"][1]),
        "success_hi": cell(r["success_diff"][2]), "contact_diff": cell(r["contact_diff"][0]),
        "contact_lo": cell(r["contact_diff"][1]), "contact_hi": cell(r["contact_diff"][2]),
        "mcnemar_b": cell(r["discordant"][0]), "mcnemar_c": cell(r["discordant"][1]),
        "p_holm": cell(r["p_holm"]), "time_diff_s": cell(r["time_diff_s"][0]),
        "time_lo": cell(r["time_diff_s"][1]), "time_hi": cell(r["time_diff_s"][2]),
        "power": cell(r["power"]), "gate_gain": cell(r["gate_gain"]),
        "offline_hsr": cell(r["offline_hsr"]), "in_loop_fpr": cell(r["in_loop_fpr"]),
        "shadow_fpr": cell(r["shadow_fpr"])}) for r in verdict["rows"]]
    arows = [row({"family": f, "arm": r["arm"], "kind": r["kind"],
                  "point": r.get("point") or "-"},
                 {"success_rate": cell(r["success_rate"]), "contact_rate":
                  cell(r["contact_rate"]), "mean_steps": cell(r["mean_steps"]),
                  "mean_path_m": cell(r["mean_path_m"]), "mean_on_share":
                  cell(r["mean_on_share"]), "offline_fpr": cell(r.get("offline_fpr"))})
             for f, res in stored["families"].items() for r in res["records"]]
    grows = [row({"family": f, "best_rule": res["gate"]["best_rule"]},
                 {k: cell(res["gate"][k]) for k in ("no_monitor_success",
                                                    "no_monitor_contact", "oracle_success",
                                                    "best_rule_success", "gain",
                                                    "discordance")})
             for f, res in stored["families"].items()]
    s = stored["settings"]
    return {"tables": {
        "verdict": table(
            f"Where a learned monitor pays: the primary pair per hazard family "
            f"({s['eval_episodes']:,} evaluation episodes each, maps no monitor trained on)",
            ["family", "learned", "rule", "outcome"], VERDICT_METRICS, vrows,
            "Success: the goal without contact. Differences learned minus rule, 95 % "
            "intervals (Wald for rates, paired bootstrap for mission time in s); p: the exact "
            "McNemar test, Holm-adjusted over F1-F4 (unadjusted for the controls C1, C2); "
            "power for 2 pp from the pilot's discordance; gate_gain: the oracle's success "
            "minus the best rule's on the pilot; offline_hsr: the learned arm's test HSR "
            "(threshold 0.5) beside its in-loop false-alarm rate and its shadow's."),
        "arms": table(
            "Every arm of every family on the evaluation episodes (learned arms: means over "
            "their training seeds)", ["family", "arm", "kind", "point"], ARM_METRICS, arows,
            "on_share: the share of time responding; steps and path length per episode."),
        "gate": table(
            "The headroom gate: the pilot episodes, before any learned monitor ran",
            ["family", "best_rule"], ["no_monitor_success", "no_monitor_contact",
                                      "oracle_success", "best_rule_success", "gain",
                                      "discordance"], grows,
            "gain: the oracle's success minus the best rule's; discordance: the share of "
            "pilot episodes where the two differ (the power's input)."),
    }, "figures": ["families.png"],
        "facts": {"verdict": {k: verdict[k] for k in ("status", "text", "wins", "leak",
                                                      "powered_null")},
                  "timings": stored["timings"]}}


def doc_block(result: dict[str, Any], figure_dir: str = "figures") -> str:
    """The families' block of ``docs/monitor.md`` from the analysis's result: the primary
    pair per family, the verdict and the figure (``publish=true`` writes it)."""
    t = result["tables"]["verdict"]

    def pp(c: dict, name: str) -> str:  # a rate difference and its interval, in pp
        d, lo, hi = (100 * c[f"{name}_{k}"] for k in ("diff", "lo", "hi"))
        return f"{d:+.1f} pp [{lo:+.1f}, {hi:+.1f}]"

    lines = [f"**{t['title']}.** Differences learned minus rule with 95 % intervals; p: "
             "the exact McNemar test, Holm over F1-F4 (unadjusted for the controls C1, C2); "
             "power for 2 pp from the pilot's discordance; in-loop and shadow FPR on the "
             "counterfactually safe ticks.", "",
             "| family | learned arm | best rule | success, learned / rule | success "
             "difference | contact difference | McNemar b:c, p | power | offline HSR | "
             "in-loop / shadow FPR | outcome |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in t["rows"]:
        c = {k: v["ours"] for k, v in r["cells"].items()}
        lab = r["labels"]
        p = "" if c["p_holm"] is None or np.isnan(c["p_holm"]) else (
            ", p < 0.001" if c["p_holm"] < 0.001 else f", p = {c['p_holm']:.3f}")
        power = "-" if c["power"] is None or np.isnan(c["power"]) else f"{c['power']:.2f}"
        lines.append(
            f"| {lab['family']} | {lab['learned']} | `{lab['rule']}` | "
            f"{c['learned_success']:.3f} / {c['rule_success']:.3f} | "
            f"{pp(c, 'success')} | {pp(c, 'contact')} | "
            f"{c['mcnemar_b']:.0f}:{c['mcnemar_c']:.0f}{p} | {power} | "
            f"{c['offline_hsr']:.3f} | {c['in_loop_fpr']:.3f} / {c['shadow_fpr']:.3f} | "
            f"{lab['outcome']} |")
    v = result["facts"]["verdict"]
    return "\n".join([*lines, "", f"**Verdict: {v['status']}.** {v['text']}", "",
                      f"![hazard families]({figure_dir}/families.png)"])


def figure(stored: dict[str, Any], path: Path) -> None:
    """Success against the share of time responding, every arm, one panel per family."""
    import matplotlib.pyplot as plt

    fams = list(stored["families"])
    cols = min(3, len(fams))
    rows = -(-len(fams) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.6 * rows), squeeze=False)
    axes = axes.ravel()
    for ax in axes[len(fams):]:
        ax.set_visible(False)
    colours = {"none": "black", "always": "grey", "oracle": "gold", "rule": "tab:blue",
               "learned": "tab:red"}
    for ax, f in zip(axes[:len(fams)], fams, strict=True):
        for r in stored["families"][f]["records"]:
            ax.scatter(r["mean_on_share"], r["success_rate"], c=colours[r["kind"]], s=22,
                       marker="*" if r["kind"] == "oracle" else "o")
            ax.annotate(r["arm"].replace("rule_", "").replace(" fixed", ""),
                        (r["mean_on_share"], r["success_rate"]), fontsize=6)
        ax.set_title(f)
        ax.set_xlabel("share of time responding")
        ax.set_ylabel("success (goal without contact)")
    path.parent.mkdir(parents=True, exist_ok=True)
    save_png(fig, path, dpi=120)
