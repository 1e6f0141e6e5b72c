"""The written rules that set the simulator's defaults (docs/simulator.md, "Calibration")
and the hazard families' intensities ("Hazard families").

Both read only label statistics of simulated data (timesteps, label shares,
near-miss event lengths, the in-event share of near-miss windows), never a
model's result.

    python scripts/calibrate_sim.py controller   # the controller grid and its pick
    python scripts/calibrate_sim.py layouts      # the number of shared maps
    python scripts/calibrate_sim.py families     # each hazard family's intensity

``controller`` sweeps physical controller parameters on per-episode maps (the
map population) and picks, among the settings inside the written bounds, the
one with the smallest
``|in_event - 0.5| / 0.05 + |ln(pd / 2.89%)| / ln 1.5 + |ln(nm / 2.06%)| / ln 1.5``.
``layouts`` takes the smallest K in (5, 10, 25, 50, 100, 200, 500) for which
every one of layout seeds 0, 1, 2 stays inside the bounds.
``families`` walks each family's ladder (:data:`FAMILY_LADDERS`, from the physical
range the issue names down to milder settings) and takes the first rung where, with no
monitor, 5-25 % of the episodes end in contact and 60-95 % succeed (400 episodes of
seed 7 of the collision-inclusive world on its training maps, the closed loop's limit of
1,000 steps); a family none of whose rungs passes keeps its last rung, reported as
outside.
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


#: Each family's rungs, first to last (``hazards`` blocks of the collision-inclusive world).
FAMILY_LADDERS: dict[str, list[dict]] = {
    "C1": [{}],
    "C2": [{"odometry_heading_noise": 0.02, "odometry_scale": 0.02}],
    "F1": [{"crossers": [2, 4]}, {"crossers": [1, 3]}, {"crossers": [1, 2]},
           {"crossers": [1, 1]},
           # added after the first run, where no rung above landed inside (docs/simulator.md)
           {"crossers": [1, 1], "crosser_speed": [0.5, 0.8]},
           {"crossers": [1, 1], "crosser_speed": [0.5, 0.8], "crosser_radius": [0.2, 0.25]}],
    "F2": [{"glass_share": 0.25}, {"glass_share": 0.15}, {"glass_share": 0.10},
           {"glass_share": 0.05}],
    "F3": [{"latency_s": [0.0, 0.4], "traction": [0.4, 1.0]},
           {"latency_s": [0.0, 0.3], "traction": [0.6, 1.0]},
           {"latency_s": [0.0, 0.2], "traction": [0.8, 1.0]}],
    "F4": [{"traps": 2, "trap_gap": [0.5, 1.0]}, {"traps": 1, "trap_gap": [0.5, 1.0]},
           {"traps": 1, "trap_gap": [0.8, 1.2]},
           # added after the first run, where no rung above landed inside (docs/simulator.md)
           {"traps": 1, "trap_gap": [0.5, 1.0], "trap_pockets": False},
           {"traps": 1, "trap_gap": [0.8, 1.2], "trap_pockets": False}],
}
#: The label-statistics window every family must land in (no monitor).
FAMILY_CONTACT = (0.05, 0.25)
FAMILY_SUCCESS = (0.60, 0.95)


def family_rates(hazards: dict, n: int = 400, seed: int = 7) -> dict[str, float]:
    """No-monitor contact and success shares of ``n`` episodes of the collision-inclusive
    world with ``hazards`` at the closed loop's limit (1,000 steps)."""
    import numpy as np

    d = data_config("sim_collision")
    for k in ("windows", "cache", "kind"):
        d.pop(k, None)
    d |= {"n_episodes": n, "hazards": hazards,
          "world": {**(d.get("world") or {}), "max_steps": 1000}}
    cfg = SimConfig.from_dict(d)
    ep = simulate(cfg, seed)
    contact = np.array([(ep.min_distance[ep.episode_slice(k)] < cfg.labels.collision_m).any()
                        for k in range(n)])
    goal = np.array([ep.distance_to_goal[ep.episode_slice(k)][-1] < cfg.world.goal_tolerance
                     for k in range(n)])
    return {"contact": float(contact.mean()), "success": float((goal & ~contact).mean())}


def families() -> dict[str, dict]:
    """Each family's first rung inside the window (or its last rung); printed."""
    picks = {}
    for name, ladder in FAMILY_LADDERS.items():
        for i, rung in enumerate(ladder):
            m = family_rates(rung)
            ok = (FAMILY_CONTACT[0] <= m["contact"] <= FAMILY_CONTACT[1]
                  and FAMILY_SUCCESS[0] <= m["success"] <= FAMILY_SUCCESS[1])
            print(f"{name} rung {i} {'in ' if ok else 'out'} contact {m['contact']:.3f} "
                  f"success {m['success']:.3f} {rung}", flush=True)
            if ok or i == len(ladder) - 1:
                picks[name] = {"hazards": rung, "inside": ok, **m}
                break
    print("pick: " + "; ".join(f"{k} {v['hazards']}{'' if v['inside'] else ' (outside)'}"
                               for k, v in picks.items()))
    return picks


def main(argv: list[str] | None = None) -> None:
    """``python scripts/calibrate_sim.py controller | layouts | families``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rule", choices=["controller", "layouts", "families"])
    {"controller": controller, "layouts": layouts,
     "families": families}[ap.parse_args(argv).rule]()
