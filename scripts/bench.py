"""Benchmarks: each figure printed beside its baseline, measured in the same run.

    python scripts/bench.py sim          # compiled simulator vs the NumPy reference
    python scripts/bench.py features     # windows + features vs a per-window loop
    python scripts/bench.py train        # Lightning LR / MLP vs scikit-learn
    python scripts/bench.py monitor      # exported monitor latency vs the in-Python pipeline
    python scripts/bench.py closed_loop  # lockstep closed loop vs the step-by-step loop
    python scripts/bench.py all

Results are also written as JSON to ``logs/bench/<name>.json``.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run from a checkout without installing, too


def _best(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def _estimator(name: str, **over):
    """The estimator factory of ``configs/model/<name>.yaml`` with overrides."""
    from hydra import compose, initialize_config_dir

    from navfail.models.factory import estimator_factory

    with initialize_config_dir(str(ROOT / "configs" / "model"), version_base="1.3"):
        return estimator_factory({**dict(compose(name)), **over})


def _spec(name: str, table, scheme: str, **over):
    """The :class:`~navfail.experiments.spec.RunSpec` of ``configs/model/<name>.yaml``
    (with overrides) under ``scheme`` on ``table``."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from navfail.experiments.spec import RunSpec

    with initialize_config_dir(str(ROOT / "configs" / "model"), version_base="1.3"):
        cfg = {**OmegaConf.to_container(compose(name), resolve=True), **over}
    return RunSpec.build(data="sim", table=table, model=name, model_cfg=cfg, scheme=scheme)


def bench_sim(args: argparse.Namespace) -> dict:
    import numba

    from navfail.sim import SimConfig, reference, simulate

    cfg = SimConfig.from_dict({"n_episodes": args.episodes})
    t0 = time.perf_counter()
    ep = simulate(cfg, 0)
    first = time.perf_counter() - t0
    full = _best(lambda: simulate(cfg, 0), args.repeats)
    n_ref = min(args.reference_episodes, cfg.n_episodes)
    ids = np.arange(n_ref)
    sub = simulate(cfg, 0, ids)
    same = _best(lambda: simulate(cfg, 0, ids), args.repeats)
    t0 = time.perf_counter()
    ref_steps = sum(len(reference.run_episode(cfg, 0, int(k)).records["x"]) for k in ids)
    ref_time = time.perf_counter() - t0
    assert ref_steps == sub.n_steps, "reference and compiled disagree on episode lengths"
    out = {
        "threads": numba.get_num_threads(),
        "episodes": cfg.n_episodes,
        "timesteps": ep.n_steps,
        "first_call_s": first,
        "compiled_full_s": full,
        "compiled_full_steps_per_s": ep.n_steps / full,
        "same_episodes": n_ref,
        "same_episodes_timesteps": sub.n_steps,
        "compiled_same_steps_per_s": sub.n_steps / same,
        "reference_same_steps_per_s": ref_steps / ref_time,
    }
    out["speedup_same_episodes"] = out["compiled_same_steps_per_s"] / out[
        "reference_same_steps_per_s"]
    out["speedup_full_vs_reference_rate"] = out["compiled_full_steps_per_s"] / out[
        "reference_same_steps_per_s"]
    print(f"sim  ({out['threads']} threads, {platform.processor() or platform.machine()})")
    print(f"  compiled, {cfg.n_episodes} episodes ({ep.n_steps:,} steps): {full:.3f} s "
          f"= {out['compiled_full_steps_per_s']:,.0f} steps/s  (first call incl. "
          f"compile/cache load {first:.2f} s)")
    print(f"  same {n_ref} episodes ({sub.n_steps:,} steps): compiled "
          f"{out['compiled_same_steps_per_s']:,.0f} steps/s vs reference "
          f"{out['reference_same_steps_per_s']:,.0f} steps/s  -> "
          f"{out['speedup_same_episodes']:.0f}x")
    print(f"  full-run rate vs reference rate: {out['speedup_full_vs_reference_rate']:.0f}x")
    return out


def bench_features(args: argparse.Namespace) -> dict:
    import torch

    from navfail.data.simulated import feature_extractor_for, sim_windows
    from navfail.features import extract_features, features_one_window
    from navfail.sim import SimConfig, simulate

    cfg = SimConfig.from_dict({"n_episodes": args.episodes})
    ep = simulate(cfg, 0)
    fx = feature_extractor_for(cfg)  # the pipeline's extractor (clearance channel)
    sim_windows(ep, cfg, 10, 3, 50)  # compile the window kernel before timing

    def pipeline():
        ws = sim_windows(ep, cfg, 10, 3, 50)
        return ws, extract_features(ws.raw, fx)

    t0 = time.perf_counter()
    ws, feats = pipeline()
    t_win_feat = time.perf_counter() - t0
    best = _best(pipeline, args.repeats)
    n = min(args.baseline_windows, len(ws))
    idx = np.linspace(0, len(ws) - 1, n).astype(np.int64)
    t0 = time.perf_counter()
    base = np.stack([features_one_window(ws.raw[i], clearance=fx.clearance) for i in idx])
    t_base = time.perf_counter() - t0
    err = float(np.abs(base - feats[idx]).max())
    ours_rate = len(ws) / best
    base_rate = n / t_base
    out = {"torch_threads": torch.get_num_threads(), "episodes": cfg.n_episodes,
           "timesteps": ep.n_steps, "windows": len(ws), "windows_plus_features_s": best,
           "first_run_s": t_win_feat, "windows_per_s": ours_rate,
           "baseline_windows": n, "baseline_windows_per_s": base_rate,
           "speedup": ours_rate / base_rate,
           "baseline_full_estimate_s": len(ws) / base_rate, "max_abs_diff": err}
    print(f"features  ({out['torch_threads']} torch threads)")
    print(f"  windows + 21 features, {cfg.n_episodes} episodes ({ep.n_steps:,} steps -> "
          f"{len(ws):,} windows): {best:.2f} s = {ours_rate:,.0f} windows/s")
    print(f"  per-window NumPy loop on {n:,} of them: {base_rate:,.0f} windows/s "
          f"(~{out['baseline_full_estimate_s']:.0f} s for all)  -> {out['speedup']:.0f}x; "
          f"max |diff| {err:.1e}")
    return out


def bench_train(args: argparse.Namespace) -> dict:
    import warnings

    import torch
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.linear_model import LogisticRegression
    from sklearn.metrics import roc_auc_score
    from sklearn.neural_network import MLPClassifier

    from navfail.data.datamodules import NavDataModule
    from navfail.data.simulated import build_sim_table, load_episodes
    from navfail.sim import SimConfig
    from navfail.weighting import sample_weights

    cfg = SimConfig.from_dict({"n_episodes": args.episodes})
    ep, _ = load_episodes(cfg, 0, ROOT / ".cache")
    table = build_sim_table(ep, cfg)
    dm = NavDataModule(table, 0, val_fraction=0.0,
                       weight_fn=lambda c, ctx, y: sample_weights("class_balanced", c, ctx, y))
    dm.setup()
    fit, test = dm.dataset("fit").tensors, dm.dataset("test").tensors
    X, y, w = fit["features"].numpy(), fit["target"].numpy().astype(int), fit["weight"].numpy()
    Xt, yt = test["features"].numpy(), test["target"].numpy().astype(int)

    def model(name, **over):
        return _estimator(name, **over)()

    def timed(fn):
        t = time.perf_counter()
        r = fn()
        return r, time.perf_counter() - t

    lit_lr, t_lit_lr = timed(lambda: model("lr").fit(X, y, sample_weight=w))
    sk_lr, t_sk_lr = timed(lambda: LogisticRegression(C=1.0, max_iter=1000).fit(
        X, y, sample_weight=w))
    epochs = args.mlp_epochs
    lit_mlp, t_lit_mlp = timed(lambda: model("mlp", max_epochs=epochs, patience=0).fit(
        X, y, sample_weight=w))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        sk_mlp, t_sk_mlp = timed(lambda: MLPClassifier(
            hidden_layer_sizes=(128, 64, 32), batch_size=1024, max_iter=epochs, tol=0.0,
            n_iter_no_change=epochs + 1, random_state=0).fit(X, y))

    def auc(est):
        return float(roc_auc_score(yt, est.predict_proba(Xt)[:, 1]))

    out = {"torch_threads": torch.get_num_threads(), "n_fit": len(y),
           "lr_lightning_s": t_lit_lr, "lr_sklearn_s": t_sk_lr,
           "lr_ratio": t_lit_lr / t_sk_lr, "lr_auroc": [auc(lit_lr), auc(sk_lr)],
           "mlp_epochs": epochs, "mlp_lightning_s": t_lit_mlp, "mlp_sklearn_s": t_sk_mlp,
           "mlp_ratio": t_lit_mlp / t_sk_mlp, "mlp_auroc": [auc(lit_mlp), auc(sk_mlp)]}
    print(f"train  (fold 0 of the primary dataset: {len(y):,} fit windows, "
          f"{out['torch_threads']} torch threads)")
    print(f"  LR  Lightning L-BFGS {t_lit_lr:.2f} s vs scikit-learn lbfgs {t_sk_lr:.2f} s -> "
          f"{out['lr_ratio']:.2f}x the time (goal <= 2x); AUROC {out['lr_auroc'][0]:.4f} vs "
          f"{out['lr_auroc'][1]:.4f}")
    print(f"  MLP {epochs} epochs: Lightning {t_lit_mlp:.2f} s vs scikit-learn MLPClassifier "
          f"{t_sk_mlp:.2f} s -> {out['mlp_ratio']:.2f}x the time (goal < 1x); AUROC "
          f"{out['mlp_auroc'][0]:.4f} vs {out['mlp_auroc'][1]:.4f}")
    if args.full_mlp:
        spec = _spec("mlp", table, "adaptive")
        t0 = time.perf_counter()
        for k in range(5):
            spec.run_fold(table, k)
        out["mlp_5fold_s"] = time.perf_counter() - t0
        print(f"  whole 5-fold MLP x adaptive run (early stopping): {out['mlp_5fold_s']:.1f} s "
              f"(goal < 120 s)")
    return out


def bench_monitor(args: argparse.Namespace) -> dict:
    import torch

    from navfail.data.simulated import build_sim_table, load_episodes
    from navfail.experiments.crossval import fold_meta
    from navfail.monitor.export import make_monitor
    from navfail.monitor.module import script
    from navfail.sim import SimConfig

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
        res = _spec(name, table, "fixed", max_epochs=2).run_fold(table, 0)
        est, dm = res.extra["estimator"], res.extra["datamodule"]
        eager = make_monitor(est.module_.net, name, fold_meta(dm) | {"threshold": 0.5})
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
    out["push"] = _bench_push(monitors, table, args.latency_calls)
    out["features"] = _bench_extractor(raw, args.latency_calls, table.info["feature_config"])
    f = out["features"]
    print(f"  features alone: scripted extractor p50 {f['scripted_p50_us']:.0f} us "
          f"({f['aten_ops']} aten operations in its graph) | NumPy per-window loop p50 "
          f"{f['numpy_p50_us']:.0f} us | ratio {f['numpy_p50_us'] / f['scripted_p50_us']:.2f}x")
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


def bench_closed_loop(args: argparse.Namespace) -> dict:
    """Monitored steps per second with the MLP monitor in the loop: all episodes in lockstep
    with one batched monitor call per tick, against one episode and one call at a time."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from navfail.data.load import load_table
    from navfail.experiments.closed_loop import train_monitor
    from navfail.experiments.lockstep import LearnedMonitor, Policy, run_lockstep
    from navfail.experiments.step_loop import run_condition
    from navfail.sim import SimConfig

    with initialize_config_dir(str(ROOT / "configs"), version_base="1.3"):
        c = compose("closed_loop", overrides=["data.n_episodes=600"])
    data = OmegaConf.to_container(c.data, resolve=True)
    cfg = SimConfig.from_dict(data)
    with initialize_config_dir(str(ROOT / "configs" / "model"), version_base="1.3"):
        model = {**dict(compose("mlp")), "max_epochs": 2}
    table = load_table(data, 0, ROOT / ".cache")
    monitor, *_ = train_monitor(table, model, "fixed", {}, 0, 0.5)
    # torch and numba take turns within a tick, so both may use every core
    n, ref_n = args.closed_loop_episodes, args.reference_closed_loop_episodes
    src = LearnedMonitor(monitor, 0.5, "mlp fixed")
    run_lockstep(cfg, 1, 4, src, Policy())  # compile
    out = run_lockstep(cfg, 1, n, src, Policy())
    # best of --repeats for both sides: one 0.7 s run varies by +-10 % on a shared machine
    lock_s = _best(lambda: run_lockstep(cfg, 1, n, src, Policy()), args.repeats)
    lock = float((out.steps - 1).sum()) / lock_s
    ref = run_condition(cfg, 1, ref_n, monitor, "scale", 0.3)
    ref_s = _best(lambda: run_condition(cfg, 1, ref_n, monitor, "scale", 0.3), args.repeats)
    step = (ref["timesteps"] - ref_n) / ref_s
    same = (out.steps[:ref_n] - 1).sum() == ref["timesteps"] - ref_n
    print(f"closed_loop  (MLP monitor in the loop, collision-inclusive data, speed x0.3 on alert)"
          f"\n  lockstep     {n} episodes: {lock:>10,.0f} monitored steps/s ({lock_s:.2f} s, "
          f"best of {args.repeats})"
          f"\n  step by step {ref_n} episodes: {step:>10,.0f} monitored steps/s ({ref_s:.2f} s, "
          f"best of {args.repeats})"
          f"\n  ratio {lock / step:.1f}x (target >= 50x, >= 250,000 steps/s); same steps on "
          f"the shared episodes: {bool(same)}")
    return {"lockstep_steps_per_s": lock, "step_by_step_steps_per_s": step,
            "ratio": lock / step, "episodes": n, "reference_episodes": ref_n,
            "same_steps": bool(same)}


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


def _bench_push(monitors: dict, table, calls: int) -> dict:
    """Streaming latency at batch 1 on one thread: ``StreamingMonitor.push`` (incremental
    window statistics) against the scripted module's ``push`` (the whole window again),
    on the same stream of simulated steps."""
    import torch

    from navfail.monitor.streaming import StreamingMonitor
    from navfail.sim import SimConfig, simulate

    cfg = SimConfig.from_dict({"n_episodes": 4})
    ep = simulate(cfg, 11)
    cols = [ep.x, ep.y, ep.theta, ep.v, ep.omega, *ep.readings.T]
    if table.info["feature_config"].get("clearance", False):
        cols.append(ep.clearance)
    steps = np.stack(cols, 1).astype(np.float32)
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


BENCHES = {"sim": bench_sim, "features": bench_features, "train": bench_train,
           "monitor": bench_monitor, "closed_loop": bench_closed_loop}


def _positive(text: str) -> int:
    """An argparse type: an integer >= 1 (argparse names the option in its error)."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {v}")
    return v


def main(argv: list[str] | None = None) -> int:
    from navfail.files import write_json

    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("which", nargs="?", default="all", choices=[*BENCHES, "all"])
    p.add_argument("--episodes", type=_positive, default=2000)
    p.add_argument("--reference-episodes", type=_positive, default=40)
    p.add_argument("--baseline-windows", type=_positive, default=3000)
    p.add_argument("--repeats", type=_positive, default=3)
    p.add_argument("--mlp-epochs", type=_positive, default=20)
    p.add_argument("--latency-calls", type=_positive, default=3000)
    p.add_argument("--closed-loop-episodes", type=_positive, default=300)
    p.add_argument("--reference-closed-loop-episodes", type=_positive, default=20)
    p.add_argument("--full-mlp", action=argparse.BooleanOptionalAction, default=True)
    p.add_argument("--out-dir", type=Path, default=ROOT / "logs" / "bench")
    args = p.parse_args(argv)
    names = list(BENCHES) if args.which == "all" else [args.which]
    for name in names:
        write_json(args.out_dir / f"{name}.json", BENCHES[name](args))
    return 0


if __name__ == "__main__":
    sys.exit(main())
