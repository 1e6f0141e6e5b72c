"""The closed loop's rendering: its Markdown table, console lines and frontier figure
(the experiment itself is :mod:`study.closed_loop`)."""

from __future__ import annotations

from pathlib import Path

from navfail.files import atomic_write


def row_text(r: dict) -> str:
    """One condition as a line of text (the script's console summary)."""
    return (f"{r['maps']:<8} {r['max_steps']:>5} {r['name']:<34} {r['policy']:<14} "
            f"contacts {r['episodes_in_contact']:>6.1f}  success {r['success_rate']:.3f}  "
            f"extra time p50 {r.get('extra_time_p50_s', float('nan')):+.1f} s  "
            f"responding {r['slowed_fraction']:.2f}")


def markdown_table(records: list[dict]) -> str:
    """The conditions as a Markdown table, with 95 % intervals over episodes."""
    head = ("| maps | limit | condition | kind | policy | episodes in contact (95 % CI) | "
            "success rate (95 % CI) | goal rate | extra time p50 / p90 (s) | time "
            "responding | offline FPR |")
    lines = [head, "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in records:
        c, g = r["episodes_in_contact_ci95"], r["success_rate_ci95"]
        off = "-" if r.get("offline_fpr") is None else f"{r['offline_fpr']:.3f}"
        lines.append(f"| {r['maps']} | {r['max_steps']} | {r['name']} | {r['kind']} | "
                     f"{r['policy']} | {r['episodes_in_contact']:.1f} ({c[0]:.0f}-{c[1]:.0f}) | "
                     f"{r['success_rate']:.3f} ({g[0]:.3f}-{g[1]:.3f}) | "
                     f"{r['goal_rate']:.3f} | {r['extra_time_p50_s']:+.1f} / "
                     f"{r['extra_time_p90_s']:+.1f} | {r['slowed_fraction']:.3f} | {off} |")
    return "\n".join(lines)


#: How a comparison's winner reads (its ``first`` side is the learned one).
WINNER_WORDS = {"first": "learned", "second": "rules", "neither": "neither"}


def verdict_table(verdict: dict) -> str:
    """The closed loop's verdict as Markdown: one row per map set, time limit and
    success-rate floor (the pair compared on the judging episodes and who wins), then
    the verdict in one sentence."""
    lines = ["| maps | limit | success floor | best learned | best rule | contacts learned "
             "| contacts rule | difference (95 % CI) | winner |",
             "|---|---|---|---|---|---|---|---|---|"]
    who = WINNER_WORDS
    for g in verdict.get("groups", []):
        for f in g["floors"]:
            q = f["q1"]
            if q is None:
                lines.append(f"| {g['maps']} | {g['max_steps']} | {f['floor']:g} | - | - | - "
                             "| - | no comparison | - |")
                continue
            lines.append(f"| {g['maps']} | {g['max_steps']} | {f['floor']:g} | "
                         f"{q['first']} ({q['first_policy']}) | {q['second']} "
                         f"({q['second_policy']}) | {q['first_contacts']:.1f} | "
                         f"{q['second_contacts']:.1f} | {q['diff']:+.1f} ({q['lo']:+.1f} to "
                         f"{q['hi']:+.1f}) | {who[q['winner']]} |")
    return "\n".join(lines) + "\n\n" + verdict_sentence(verdict)


def verdict_sentence(verdict: dict) -> str:
    """The headline in one sentence: its status and the floors each side wins."""
    return (f"Verdict: **{verdict['status']}** on {verdict['headline_maps']} maps: the "
            f"learned monitor wins at {verdict['learned_wins']} success-rate floor(s), the "
            f"rules at {verdict['rule_wins']}.")


def frontier_figure(records: list[dict], path: Path) -> None:
    """Contacts against goal rate and against time to goal, every condition, Pareto set
    highlighted."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {"none": "black", "always": "#777777", "rule": "#dd8452", "oracle": "#55a868",
               "class_balanced": "#4c72b0", "fixed": "#c44e52", "dynamic": "#8172b3",
               "adaptive": "#937860"}
    maps = list(dict.fromkeys(r["maps"] for r in records))
    fig, axes = plt.subplots(1, len(maps), figsize=(6 * len(maps), 4.6), dpi=110,
                             squeeze=False)
    for ax, m in zip(axes[0], maps, strict=True):
        group = [r for r in records if r["maps"] == m]
        seen = set()
        for r in group:
            key = r["weighting"] or r["kind"]
            ax.scatter(r["success_rate"], r["episodes_in_contact"],
                       s=40 if r["pareto"] else 14, c=colours.get(key, "grey"),
                       edgecolors="black" if r["pareto"] else "none",
                       label=None if key in seen else key, alpha=0.85)
            seen.add(key)
        front = sorted((r for r in group if r["pareto"]), key=lambda r: r["success_rate"])
        ax.plot([r["success_rate"] for r in front], [r["episodes_in_contact"] for r in front],
                color="black", lw=0.8, ls="--", label="Pareto set")
        ax.set_title(f"{m} maps", fontsize=9)
        ax.set_xlabel("success rate (goal without contact)")
        ax.set_ylabel("episodes ending in contact")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7, loc="upper left")
    fig.suptitle("Closed loop: every condition (large, outlined: Pareto set on contacts and "
                 "success rate; learned monitors averaged over their training seeds)",
                 fontsize=10)
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, format="png"))
    plt.close(fig)
