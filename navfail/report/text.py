"""Plain-text tables for the terminal."""

from __future__ import annotations

from navfail.metrics.evaluation import COLLISION, SAFETY, STANDARD
from navfail.paper_dataset import dataset_reference, implied_failure_windows, window_reference


def _row(label: str, ours: str, paper: str = "") -> str:
    return f"  {label:<24}{ours:>14}{paper:>14}"


def format_dataset_summary(s: dict) -> str:
    """A dataset summary (from :func:`navfail.data.simulated.summarize`) beside the paper's."""
    ref = dataset_reference(s.get("name", "")) or {}
    rshares = ref.get("shares", {})

    if ref and s["episodes"] != ref["episodes"]:
        ref, rshares = {}, {}  # the paper's figures are for its own dataset size
    lines = [f"dataset {s.get('name', '?')} (seed {s.get('seed', '?')})"
             + ("  [from cache]" if s.get("from_cache") else ""),
             _row("", "navfail", "paper" if ref else "")]
    lines.append(_row("episodes", f"{s['episodes']:,}", f"{ref['episodes']:,}" if ref else ""))
    lines.append(_row("timesteps", f"{s['timesteps']:,}",
                     f"{ref['timesteps']:,}" if ref else ""))
    for k in ("normal", "path_deviation", "near_miss", "collision"):
        lines.append(_row(f"{k} share", f"{100 * s['shares'][k]:.2f}%",
                         f"{100 * rshares[k]:.2f}%" if k in rshares else ""))
    lines.append(_row("episodes in contact", f"{s['episodes_in_contact']:,}",
                     f"{ref['episodes_in_contact']:,}" if ref else ""))
    if "collision_timesteps" in s:
        lines.append(_row("collision timesteps", f"{s['collision_timesteps']:,}"))
    lines.append(_row("episodes reaching goal", f"{s['episodes_reaching_goal']:,}"))
    lines.append(_row("mean episode length", f"{s['mean_episode_length']:.1f}"))
    if "layouts" in s:
        lay = s["layouts"]
        lines.append(_row("obstacle maps", f"{lay['distinct']:,} ({lay['mode']}, "
                                           f"layout seed {lay['layout_seed']})"))
        lines.append(_row("sensing", s.get("sensing", "?")))
    ev = s.get("near_miss_events") or {}
    if ev.get("events"):
        lines.append(_row("near-miss events", f"{ev['events']:,}"))
        lines.append(_row("  mean / median length",
                         f"{ev['mean_steps']:.1f} / {ev['p50_steps']:.0f} steps",
                         "~55 steps" if ref else ""))
    if "wall_time_s" in s:
        lines.append(_row("wall time", f"{s['wall_time_s']:.2f} s"))
    lines.append("  per configuration (episodes, path_deviation / near_miss / collision):")
    for name, c in s.get("per_configuration", {}).items():
        sh = c["shares"]
        lines.append(f"    {name:<14}{c['episodes']:>6}   {100 * sh['path_deviation']:6.2f}% "
                     f"{100 * sh['near_miss']:6.2f}% {100 * sh['collision']:7.3f}%")
    return "\n".join(lines)


def format_window_summary(w: dict, name: str, episodes: int | None = None) -> str:
    """Window counts (from :func:`navfail.data.simulated.summarize_windows`) beside the paper's.

    The paper's column is shown only when ``episodes`` matches the paper's dataset size.
    """
    ref = window_reference(name) or {}
    dref = dataset_reference(name) or {}
    if episodes is not None and episodes != dref.get("episodes"):
        ref = {}
    c, s = w["candidate"], w["subsampled"]
    cfg = w["config"]

    def num(k: str) -> str:
        return f"{ref[k]:,}" if k in ref else ""

    rs = ref.get("candidate_shares", {})
    lines = [f"windows (w={cfg['window']}, stride={cfg['stride']}, h={cfg['horizon']})",
             _row("candidate windows", f"{c['windows']:,}", num("candidate_windows"))]
    for k in ("normal", "path_deviation", "near_miss", "collision"):
        lines.append(_row(f"  {k}", f"{100 * c[k]:.2f}%",
                         f"{100 * rs[k]:.2f}%" if k in rs else ""))
    lines.append(_row("  failure windows", f"{c['failure']:,}"))
    if "collision_windows" in ref:
        lines.append(_row("  collision windows", f"{round(c['collision'] * c['windows']):,}",
                         num("collision_windows")))
        lines.append(_row("  failure rate", f"{100 * c['failure'] / max(c['windows'], 1):.1f}%",
                         f"{100 * ref['failure_rate']:.1f}%"))
    lines.append(_row(f"after subsampling (n_normal={cfg['n_normal']})", ""))
    lines.append(_row("  windows", f"{s['windows']:,}", num("subsampled_windows")))
    lines.append(_row("  normal", f"{s['windows'] - s['failure']:,}", num("subsampled_normal")))
    lines.append(_row("  failure", f"{s['failure']:,}", num("subsampled_failure")))
    implied = implied_failure_windows()
    for k in ("path_deviation", "near_miss", "collision"):
        paper_n = f"{implied[k]:,} (implied)" if k in implied else ""
        lines.append(_row(f"    {k}", f"{round(s[k] * s['windows']):,}",
                         paper_n if ref else ""))
    if "near_miss_in_event_share" in w:
        share = w["near_miss_in_event_share"]
        lines.append(_row("near-miss windows inside the event",
                         "no near-miss window" if share != share else f"{100 * share:.1f}%",
                         "~50%" if ref else ""))
    return "\n".join(lines)


CV_COLUMNS = STANDARD + SAFETY + COLLISION


def format_cv_table(summary: dict) -> str:
    """Mean +/- std over folds of every metric of a cross-validation summary."""
    agg = summary["aggregate"]
    cal = summary.get("calibration") or {"method": "none"}
    if cal["method"] == "none":
        how = f"threshold {summary['threshold']:g}"
    else:
        thr = [f["threshold"] for f in summary["folds"]]
        rule = (f"CRC alpha {cal['alpha']:g}, {cal['loss']}" if cal["method"] == "crc"
                else f"LTT alpha {cal['alpha']:g}, delta {cal['delta']:g}, {cal['loss']}"
                if cal["method"] == "ltt" else f"FPR <= {cal['target_fpr']:g}")
        how = (f"thresholds from calibration episodes ({rule}): "
               f"{min(thr):.4f}-{max(thr):.4f}")
    folds = [f["fold"] for f in summary["folds"]]
    which = (f"fold {folds[0]} of folds 0-{summary['n_folds'] - 1}"
             if len(folds) == 1 and "n_folds" in summary else f"{len(folds)} fold(s)")
    lines = [f"{summary['model']} x {summary['weighting']['scheme']} on {summary['data']} "
             f"({summary['protocol']}, {which}, {how})"]
    one = len(folds) == 1  # one fold: its value, no spread to show
    w = (summary.get("table_info") or {}).get("windows")
    if w:
        n = w["windows"]
        parts = " / ".join(f"{round(w[k] * n):,}" for k in
                           ("normal", "path_deviation", "near_miss", "collision"))
        lines.append(f"  samples: {n:,} windows = {parts} "
                     "(normal / path deviation / near-miss / collision)")
    collisions = agg.get("collision_recall", {}).get("folds_defined", 0) > 0
    for k in CV_COLUMNS:
        if k not in agg or (k in ("collision_recall", "missed_collision_cost")
                            and not collisions):
            continue  # collision rows only for data that has collisions
        a = agg[k]
        if k.startswith("missed"):
            lines.append(f"  {k:<24}{a['mean']:>12,.1f}" + (
                "" if one else f" +/- {a['std']:<10,.1f}(per fold)"))
        else:
            note = "" if a["folds_defined"] == len(summary["folds"]) else \
                f"  (defined in {a['folds_defined']} folds)"
            lines.append(f"  {k:<24}{a['mean']:>12.3f}" + (
                "" if one else f" +/- {a['std']:.3f}") + note)
    return "\n".join(lines)
