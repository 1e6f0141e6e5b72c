"""The closed loop's rendering: its Markdown table, console lines and frontier figure
(the experiment itself is :mod:`navfail.experiments.closed_loop`)."""

from __future__ import annotations

from pathlib import Path

from navfail.files import atomic_write


def row_text(r: dict) -> str:
    """One condition as a line of text (the script's console summary)."""
    return (f"{r['name']:<30} {r['policy']:<26} contacts {r['episodes_in_contact']:>4}  "
            f"goal {r['goal_rate']:.3f}  time to goal {r['mean_time_to_goal_s']:.1f} s  "
            f"slowed {r['slowed_fraction']:.2f}")


def markdown_table(records: list[dict]) -> str:
    """The conditions as a Markdown table, with 95 % intervals."""
    head = ("| condition | kind | policy | episodes in contact (95 % CI) | goal rate (95 % CI) "
            "| mean time to goal (s) | time slowed | near-miss steps |")
    lines = [head, "|---|---|---|---|---|---|---|---|"]
    for r in records:
        c, g = r["episodes_in_contact_ci95"], r["goal_rate_ci95"]
        lines.append(f"| {r['name']} | {r['kind']} | {r['policy']} | "
                     f"{r['episodes_in_contact']} ({c[0]:.0f}-{c[1]:.0f}) | "
                     f"{r['goal_rate']:.3f} ({g[0]:.3f}-{g[1]:.3f}) | "
                     f"{r['mean_time_to_goal_s']:.1f} | {r['slowed_fraction']:.3f} | "
                     f"{r['near_miss_steps']:,} |")
    return "\n".join(lines)


def frontier_figure(records: list[dict], path: Path) -> None:
    """Contacts against goal rate and against time to goal, every condition, Pareto set
    highlighted."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {"none": "black", "rule": "#dd8452", "oracle": "#55a868",
               "class_balanced": "#4c72b0", "fixed": "#c44e52", "dynamic": "#8172b3",
               "adaptive": "#937860"}
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.6), dpi=110)
    for ax, (k, xl) in zip(axes, (("goal_rate", "goal rate"),
                                  ("mean_time_to_goal_s", "mean time to goal (s)")),
                           strict=True):
        seen = set()
        for r in records:
            key = r["weighting"] or r["kind"]
            ax.scatter(r[k], r["episodes_in_contact"], s=40 if r["pareto"] else 14,
                       c=colours.get(key, "grey"), edgecolors="black" if r["pareto"] else
                       "none", label=None if key in seen else key, alpha=0.85)
            seen.add(key)
        front = sorted((r for r in records if r["pareto"]), key=lambda r: r["goal_rate"])
        if k == "goal_rate":
            ax.plot([r["goal_rate"] for r in front], [r["episodes_in_contact"] for r in front],
                    color="black", lw=0.8, ls="--", label="Pareto set")
        ax.set_xlabel(xl)
        ax.set_ylabel("episodes ending in contact")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="upper left")
    fig.suptitle("Closed loop: every condition (large, outlined: Pareto set on contacts and "
                 "goal rate)", fontsize=10)
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, format="png"))
    plt.close(fig)
