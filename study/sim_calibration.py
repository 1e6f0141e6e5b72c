"""The two written rules that set the simulator's defaults (docs/simulator.md, "Calibration").

Both read only label statistics of simulated data (timesteps, label shares,
near-miss event lengths, the in-event share of near-miss windows), never a
model's result.

    python scripts/calibrate_sim.py controller   # the controller grid and its pick
    python scripts/calibrate_sim.py layouts      # the number of shared maps

``controller`` sweeps physical controller parameters on per-episode maps (the
map population) and picks, among the settings inside the written bounds, the
one with the smallest
``|in_event - 0.5| / 0.05 + |ln(pd / 2.89%)| / ln 1.5 + |ln(nm / 2.06%)| / ln 1.5``.
``layouts`` takes the smallest K in (5, 10, 25, 50, 100, 200, 500) for which
every one of layout seeds 0, 1, 2 stays inside the bounds.
"""

from __future__ import annotations

import argparse
import copy
import itertools
import math

from navfail.cli import data_config
from navfail.data.simulated import summarize, summarize_windows
from navfail.sim import SimConfig, simulate
from navfail.windows import WindowConfig
from study.paper import PRIMARY_DATASET

#: the second, finer grid of docs/simulator.md (a first one fixed front_half_angle_deg = 90)
GRID = {"controller.front_half_angle_deg": [90.0], "controller.slow_dist": [2.0, 2.25, 2.5],
        "controller.k_rep": [2.0, 2.5, 3.0], "controller.k_tangential": [0.7, 1.0],
        "drift_rate": [0.015, 0.02]}


def measure(over: dict, seed: int = 0) -> dict[str, float]:
    """Label statistics of the primary dataset with dotted-key overrides ``over``."""
    d = data_config("sim")
    windows = WindowConfig.from_dict(d.pop("windows"))
    d = copy.deepcopy(d)
    for key, v in over.items():
        if key == "drift_rate":
            for name in ("drift", "drift_noisy"):
                d["scenarios"][name]["drift_rate"] = v
            continue
        *path, last = key.split(".")
        node = d
        for p in path:
            node = node[p]
        node[last] = v
    cfg = SimConfig.from_dict(d)
    ep = simulate(cfg, seed)
    s = summarize(ep, cfg)
    w = summarize_windows(ep, cfg, windows, seed)
    return {"timesteps": s["timesteps"], "pd": 100 * s["shares"]["path_deviation"],
            "nm": 100 * s["shares"]["near_miss"], "col": 100 * s["shares"]["collision"],
            "event_steps": s["near_miss_events"].get("mean_steps", 0.0),
            "in_event": w["near_miss_in_event_share"],
            "failure_windows": w["subsampled"]["failure"]}


def inside(m: dict[str, float]) -> bool:
    """The written bounds: timesteps +-30 %, deviation and near-miss shares within x1.5 of
    the paper's, collisions under 0.05 %."""
    ref = PRIMARY_DATASET
    pd, nm = 100 * ref["shares"]["path_deviation"], 100 * ref["shares"]["near_miss"]
    return (0.7 * ref["timesteps"] <= m["timesteps"] <= 1.3 * ref["timesteps"]
            and pd / 1.5 <= m["pd"] <= pd * 1.5 and nm / 1.5 <= m["nm"] <= nm * 1.5
            and m["col"] < 0.05)


def loss(m: dict[str, float]) -> float:
    ref = PRIMARY_DATASET
    pd, nm = 100 * ref["shares"]["path_deviation"], 100 * ref["shares"]["near_miss"]
    return (abs(m["in_event"] - 0.5) / 0.05 + abs(math.log(m["pd"] / pd)) / math.log(1.5)
            + abs(math.log(m["nm"] / nm)) / math.log(1.5))


def line(m: dict[str, float]) -> str:
    return (f"T={m['timesteps']:,} pd={m['pd']:.2f}% nm={m['nm']:.2f}% col={m['col']:.3f}% "
            f"event={m['event_steps']:.1f} steps in_event={m['in_event']:.3f} "
            f"failure_windows={m['failure_windows']:,}")


def controller() -> None:
    rows = []
    for vals in itertools.product(*GRID.values()):
        over = {"layouts": "per_episode", **dict(zip(GRID, vals, strict=True))}
        m = measure(over)
        rows.append((inside(m), loss(m), over, m))
        print(f"{'in ' if rows[-1][0] else 'out'} loss={rows[-1][1]:5.2f} "
              f"{dict(zip(GRID, vals, strict=True))} {line(m)}", flush=True)
    ok = sorted((r for r in rows if r[0]), key=lambda r: r[1])
    if ok:
        print(f"pick: {ok[0][2]} {line(ok[0][3])}")


def layouts() -> None:
    for k in (5, 10, 25, 50, 100, 200, 500):
        ms = [measure({"layouts": "shared", "n_layouts": k, "layout_seed": s}) for s in range(3)]
        for s, m in enumerate(ms):
            print(f"K={k} layout_seed={s} {'in ' if inside(m) else 'out'} {line(m)}", flush=True)
        if all(inside(m) for m in ms):
            print(f"pick: n_layouts={k}")
            return


def main(argv: list[str] | None = None) -> None:
    """``python scripts/calibrate_sim.py controller | layouts``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rule", choices=["controller", "layouts"])
    {"controller": controller, "layouts": layouts}[ap.parse_args(argv).rule]()
