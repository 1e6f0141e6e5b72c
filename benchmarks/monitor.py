"""Monitor latency in every format against the same pipeline un-scripted, and streaming push."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from benchmarks.common import ROOT, run_spec


def run(args: argparse.Namespace) -> dict:
    import torch

    from navfail.data.simulated import build_sim_table, load_episodes
    from navfail.monitor.module import script
    from navfail.sim import SimConfig
    from navfail.training.monitors import monitor_from_fold

    cfg = SimConfig.from_dict({"n_episodes": 200})
    ep, _ = load_episodes(cfg, 0, ROOT / ".cache")
    table = build_sim_table(ep, cfg, n_normal=5000)
    raw = torch.from_numpy(table.raw)
    threads = torch.get_num_threads()
    out: dict = {"batch1_threads": 1, "throughput_threads": threads}
    print(f"monitor  (batch-1 latency on 1 thread incl. validation and features; throughput "
          f"at batch 4,096 on {threads} threads)")
    monitors = {}
    for name in ("lr", "mlp", "conv1d"):
        spec = run_spec(name, table, "fixed", max_epochs=2)
        eager = monitor_from_fold(spec, spec.run_fold(table, 0))
        scripted = script(eager)
        monitors[name] = (eager, scripted)
        row = {kind: _latency(m, raw, args, threads)
               for kind, m in (("scripted", scripted), ("eager", eager))}
        out[name] = row
        s_, e_ = row["scripted"], row["eager"]
        print(f"  {name:<7} scripted p50 {s_['p50_us']:6.0f} us  p99 {s_['p99_us']:6.0f} us  "
              f"{s_['windows_per_s']:>10,.0f} windows/s | in-Python p50 {e_['p50_us']:6.0f} us "
              f" p99 {e_['p99_us']:6.0f} us  {e_['windows_per_s']:>10,.0f} windows/s | p50 "
              f"ratio {e_['p50_us'] / s_['p50_us']:.2f}x")
    out["trivial"] = _trivial(raw, args.latency_calls)
    t50 = out["trivial"]["p50_us"]
    print(f"  trivial TorchScript Linear + sigmoid (the floor of one TorchScript call) p50 "
          f"{t50:.1f} us; monitor forward / trivial: " + ", ".join(
              f"{n} {out[n]['scripted']['p50_us'] / t50:.1f}x" for n in monitors)
          + " (target <= 4x)")
    out["push"] = _bench_push(monitors, table, args.latency_calls)
    print("  StreamingMonitor.push / trivial: " + ", ".join(
        f"{n} {out['push'][n]['incremental']['p50_us'] / t50:.2f}x" for n in monitors)
        + " (target <= 0.5x)")
    for n in monitors:
        out[n]["forward_over_trivial"] = out[n]["scripted"]["p50_us"] / t50
        out["push"][n]["push_over_trivial"] = out["push"][n]["incremental"]["p50_us"] / t50
    out["features"] = _bench_extractor(raw, args.latency_calls, table.info["feature_config"])
    f = out["features"]
    print(f"  features alone: scripted extractor p50 {f['scripted_p50_us']:.0f} us "
          f"({f['aten_ops']} aten operations in its graph) | NumPy per-window loop p50 "
          f"{f['numpy_p50_us']:.0f} us | ratio {f['numpy_p50_us'] / f['scripted_p50_us']:.2f}x")
    out["trees"] = _bench_trees(table, raw, out["push"], args.latency_calls)
    # the portable formats last: exporting leaves TorchScript slower in the same process
    for name, (eager, scripted) in monitors.items():
        with torch.inference_mode():
            ref = scripted(raw[:4096])[0].numpy()
        for kind, m in _portable(eager):
            r = _latency(m, raw, args, threads)
            r["max_abs_diff_vs_scripted"] = float(np.abs(np.asarray(m(raw[:4096])[0])
                                                         - ref).max())
            out[name][kind] = r
            ratio = out[name]["scripted"]["p50_us"] / r["p50_us"]
            print(f"  {name:<7} {kind:<8} p50 {r['p50_us']:6.0f} us  p99 {r['p99_us']:6.0f} us "
                  f" {r['windows_per_s']:>10,.0f} windows/s | TorchScript p50 / this "
                  f"{ratio:.2f}x | max |p - TorchScript| {r['max_abs_diff_vs_scripted']:.1e}")
    return out


def _trivial(raw, calls: int) -> dict:
    """Batch-1 latency of a TorchScript ``Linear(21, 1)`` + sigmoid on 1 thread: what one
    TorchScript call costs with almost no work, the floor the monitor is measured against
    (scripted, as the monitor is, rather than traced: the same graph of two operations)."""
    import torch

    from navfail.monitor.module import script

    traced = script(torch.nn.Sequential(torch.nn.Linear(21, 1), torch.nn.Sigmoid()).eval())
    x = torch.randn(max(len(raw), 1), 1, 21)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    lat = _call_latency_us(traced, x, calls)
    torch.set_num_threads(threads)
    return {"p50_us": float(np.percentile(lat, 50)), "p99_us": float(np.percentile(lat, 99))}


def _latency(m, raw, args, threads: int) -> dict:
    """Batch-1 latency on one thread and throughput at batch 4,096 on ``threads``."""
    import torch

    torch.set_num_threads(1)
    lat = _call_latency_us(m, raw.unsqueeze(1), args.latency_calls)
    torch.set_num_threads(threads)
    big = raw[:4096]
    with torch.inference_mode():
        m(big)
        tput = 4096 * args.repeats / sum(_timed_call(m, big) for _ in range(args.repeats))
    return {"p50_us": float(np.percentile(lat, 50)), "p99_us": float(np.percentile(lat, 99)),
            "windows_per_s": tput}


_PORTABLE: dict = {}


def _portable(eager) -> list[tuple[str, object]]:
    """The monitor as ONNX (ONNX Runtime) and as a torch.export program, callable on a
    torch batch; built once per monitor."""
    import tempfile

    import torch

    from navfail.monitor.formats import export_onnx, export_program, load_program, onnx_session

    if id(eager) not in _PORTABLE:
        d = Path(tempfile.mkdtemp())
        sess, _ = onnx_session(export_onnx(eager, d / "m.onnx"))
        prog, _ = load_program(export_program(eager, d / "m.pt2"))

        def run_onnx(x):
            return sess.run(None, {"raw": x.numpy()})

        def run_prog(x):
            with torch.no_grad():
                return prog(x)

        _PORTABLE[id(eager)] = [("onnx", run_onnx), ("export", run_prog)]
    return _PORTABLE[id(eager)]


def _call_latency_us(fn, inputs, calls: int, warmup: int = 100) -> np.ndarray:
    """Microseconds of ``calls`` single calls of ``fn``, cycling through ``inputs``, after
    ``warmup`` untimed-in-the-result calls."""
    import torch

    lat = []
    with torch.inference_mode():
        for i in range(calls + warmup):
            x = inputs[i % len(inputs)]
            t = time.perf_counter()
            fn(x)
            lat.append(time.perf_counter() - t)
    return np.array(lat[warmup:]) * 1e6


def _stream_steps(table) -> np.ndarray:
    """Four simulated episodes as one stream of timesteps in the table's channel order."""
    from navfail.sim import SimConfig, simulate

    ep = simulate(SimConfig.from_dict({"n_episodes": 4}), 11)
    cols = [ep.x, ep.y, ep.theta, ep.v, ep.omega, *ep.readings.T]
    if table.info["feature_config"].get("clearance", False):
        cols.append(ep.clearance)
    return np.stack(cols, 1).astype(np.float32)


def _bench_push(monitors: dict, table, calls: int) -> dict:
    """Streaming latency at batch 1 on one thread: ``StreamingMonitor.push`` (incremental
    window statistics) against the scripted module's ``push`` (the whole window again),
    on the same stream of simulated steps."""
    import torch

    from navfail.monitor.streaming import StreamingMonitor

    steps = _stream_steps(table)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    out: dict = {}
    print(f"  push (one timestep, batch 1, 1 thread, {calls:,} calls after 100 warm-up)")
    for name, (_, scripted) in monitors.items():
        sm = StreamingMonitor(scripted)
        row: dict = {}
        for kind, fn in (("incremental", sm.push),
                         ("full_window", lambda s, m=scripted: m.push(torch.from_numpy(s)))):
            sm.reset()
            scripted.reset()
            lat_us = _call_latency_us(fn, steps, calls)
            row[kind] = {"p50_us": float(np.percentile(lat_us, 50)),
                         "p99_us": float(np.percentile(lat_us, 99))}
        out[name] = row
        i_, f_ = row["incremental"], row["full_window"]
        print(f"  {name:<7} StreamingMonitor.push p50 {i_['p50_us']:6.1f} us  p99 "
              f"{i_['p99_us']:6.1f} us | module.push (whole window) p50 {f_['p50_us']:6.1f} us"
              f"  p99 {f_['p99_us']:6.1f} us | p50 ratio {f_['p50_us'] / i_['p50_us']:.2f}x "
              f"(target <= 30 us)")
    torch.set_num_threads(threads)
    return out


def _bench_trees(table, raw, push: dict, calls: int) -> dict:
    """Tree monitors (XGBoost, random forest; paper sizes, ONNX Runtime on 1 thread): the
    whole-window graph at batch 1 and ``StreamingMonitor.push``, beside the MLP's push
    measured above in the same run."""
    import tempfile

    import onnxruntime as ort

    from navfail.monitor.streaming import StreamingMonitor
    from navfail.training.export import export_monitor
    from navfail.training.monitors import save_tree_checkpoint

    steps = _stream_steps(table)
    mlp = push["mlp"]["incremental"]["p50_us"]
    out: dict = {}
    tmp = Path(tempfile.mkdtemp())
    for name in ("xgb", "rf"):
        spec = run_spec(name, table, "fixed", n_jobs=1)

        ckpt = save_tree_checkpoint(spec, spec.run_fold(table, 0), tmp / name)
        path = export_monitor(ckpt, tmp / f"{name}.monitor.onnx", fmt="onnx")
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = opts.inter_op_num_threads = 1
        sess = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
        windows = raw.numpy()[:, None]
        whole = _call_latency_us(lambda x, s=sess: s.run(None, {"raw": x}), windows, calls)
        sm = StreamingMonitor(path)  # the compiled walk of its ensemble
        assert sm.tree.compiled, f"{name}: the compiled walk does not read this ensemble"
        lat = _call_latency_us(sm.push, steps, calls)
        sm.reset()
        sm.tree.walk = None  # the baseline: the ensemble in ONNX Runtime (one thread)
        lat_ort = _call_latency_us(sm.push, steps, calls)
        row = {"window_p50_us": float(np.percentile(whole, 50)),
               "push_p50_us": float(np.percentile(lat, 50)),
               "push_p99_us": float(np.percentile(lat, 99)),
               "push_onnxruntime_p50_us": float(np.percentile(lat_ort, 50))}
        row["push_over_mlp_push"] = row["push_p50_us"] / mlp
        out[name] = row
        print(f"  {name:<7} tree monitor (ONNX) whole window p50 {row['window_p50_us']:6.1f} us"
              f" | StreamingMonitor.push p50 {row['push_p50_us']:6.1f} us  p99 "
              f"{row['push_p99_us']:6.1f} us | push / MLP push {row['push_over_mlp_push']:.2f}x "
              f"(target <= 1.5x) | ensemble in ONNX Runtime: push p50 "
              f"{row['push_onnxruntime_p50_us']:6.1f} us, "
              f"{row['push_onnxruntime_p50_us'] / row['push_p50_us']:.2f}x the compiled walk's")
    return out


def _bench_extractor(raw, calls: int, feature_config: dict) -> dict:
    """Batch-1 latency of the scripted feature extractor beside the NumPy reference."""
    import torch

    from navfail.features import FeatureExtractor, features_one_window
    from navfail.monitor.module import script

    fx = script(FeatureExtractor(**feature_config))  # the data's channels (clearance)
    clearance = bool(feature_config.get("clearance", False))
    ops = sum(1 for n in fx.graph.nodes() if n.kind().startswith("aten::"))
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    lat: dict[str, np.ndarray] = {}
    # one loop per side: interleaving them would run each with the other's caches
    for kind, fn in (("scripted", fx), ("numpy", lambda x: features_one_window(x[0].numpy(),
                                                                   clearance=clearance))):
        lat[kind] = _call_latency_us(fn, raw.unsqueeze(1), calls)
    torch.set_num_threads(threads)
    return {"aten_ops": ops,
            **{f"{k}_p50_us": float(np.percentile(v, 50))
               for k, v in lat.items()}}


def _timed_call(m, x) -> float:
    import torch

    with torch.inference_mode():
        t = time.perf_counter()
        m(x)
        return time.perf_counter() - t
