"""A folder of bags imported one bag per worker process against the serial import."""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np


def run(args: argparse.Namespace) -> dict:
    from navfail.data.bags import BagImport, import_bags
    from navfail.data.sim_recordings import write_bag
    from navfail.sim import SimConfig, simulate

    cfg = SimConfig.from_dict({"n_episodes": args.bags * args.bag_episodes})
    topics = {"odom": "/odom", "scan": "/scan", "cmd": "/cmd_vel", "path": "/plan",
              "contact": "/bumper", "clearance": "/clearance"}
    settings = BagImport.from_dict({"topics": topics})
    workers = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (
        os.cpu_count() or 1)
    with tempfile.TemporaryDirectory() as d:
        folder = Path(d) / "fleet"
        for b in range(args.bags):
            ids = np.arange(b * args.bag_episodes, (b + 1) * args.bag_episodes)
            write_bag(simulate(cfg, 0, ids), cfg, folder / f"robot{b:02d}", "mcap", seed=b)
        size = sum(f.stat().st_size for f in folder.rglob("*") if f.is_file())
        times = {}
        logs = {}
        for name, n in (("serial", 1), ("parallel", workers), ("serial", 1),
                        ("parallel", workers)):
            t = time.perf_counter()
            logs[name] = import_bags(folder, settings, workers=n)
            times[name] = min(times.get(name, np.inf), time.perf_counter() - t)
    same = all(np.array_equal(logs["serial"].columns[c], logs["parallel"].columns[c])
               for c in logs["serial"].columns)
    assert same and logs["serial"].ids == logs["parallel"].ids, "parallel import differs"
    out = {"bags": args.bags, "episodes_per_bag": args.bag_episodes, "megabytes": size / 1e6,
           "workers": workers, **{f"{k}_s": v for k, v in times.items()}}
    out["speedup"] = times["serial"] / times["parallel"]
    print(f"import  ({args.bags} MCAP bags of {args.bag_episodes} episodes, "
          f"{size / 1e6:.1f} MB; best of 2)")
    for k in ("serial", "parallel"):
        print(f"  {k:<8} ({1 if k == 'serial' else workers} worker(s)): {times[k]:.2f} s = "
              f"{args.bags / times[k]:.2f} bags/s, {size / 1e6 / times[k]:.1f} MB/s")
    print(f"  parallel / serial throughput: {out['speedup']:.2f}x (same log: {same})")
    return out
