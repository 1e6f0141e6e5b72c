"""Plain-text tables for the terminal."""

from __future__ import annotations

from navfail.paper import dataset_reference


def format_dataset_summary(s: dict) -> str:
    """A dataset summary (from :func:`navfail.data.simulated.summarize`) beside the paper's."""
    ref = dataset_reference(s.get("name", "")) or {}
    rshares = ref.get("shares", {})

    def row(label: str, ours: str, paper: str = "") -> str:
        return f"  {label:<24}{ours:>14}{paper:>14}"

    lines = [f"dataset {s.get('name', '?')} (seed {s.get('seed', '?')})"
             + ("  [from cache]" if s.get("from_cache") else ""),
             row("", "navfail", "paper" if ref else "")]
    lines.append(row("episodes", f"{s['episodes']:,}", f"{ref['episodes']:,}" if ref else ""))
    lines.append(row("timesteps", f"{s['timesteps']:,}",
                     f"{ref['timesteps']:,}" if ref else ""))
    for k in ("normal", "path_deviation", "near_miss", "collision"):
        lines.append(row(f"{k} share", f"{100 * s['shares'][k]:.2f}%",
                         f"{100 * rshares[k]:.2f}%" if k in rshares else ""))
    lines.append(row("episodes in contact", f"{s['episodes_in_contact']:,}",
                     f"{ref['episodes_in_contact']:,}" if ref else ""))
    lines.append(row("episodes reaching goal", f"{s['episodes_reaching_goal']:,}"))
    lines.append(row("mean episode length", f"{s['mean_episode_length']:.1f}"))
    if "wall_time_s" in s:
        lines.append(row("wall time", f"{s['wall_time_s']:.2f} s"))
    lines.append("  per configuration (episodes, path_deviation / near_miss / collision):")
    for name, c in s.get("per_configuration", {}).items():
        sh = c["shares"]
        lines.append(f"    {name:<14}{c['episodes']:>6}   {100 * sh['path_deviation']:6.2f}% "
                     f"{100 * sh['near_miss']:6.2f}% {100 * sh['collision']:7.3f}%")
    return "\n".join(lines)
