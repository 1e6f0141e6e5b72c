"""Where the reproduction's fitting time goes: one fold of every model on one thread and
on every core, the forest with every window or a quarter per tree, and Lightning's
training loop against a plain loop over the same batches."""

from __future__ import annotations

import argparse
import time

from benchmarks.common import ROOT, run_spec


def run(args: argparse.Namespace) -> dict:
    from navfail.cli import data_config
    from navfail.data.load import load_table
    from study.launchers import cpu_count, task_threads

    table = load_table(data_config("sim"), 0, ROOT / ".cache")
    cores = cpu_count()
    out: dict = {"cores": cores, "fit_rows_fold0": None}
    print(f"fit  (fold 0 of the primary dataset, class-balanced; 1 thread vs {cores})")

    def fit_seconds(name: str, threads: int, **over) -> float:
        spec = run_spec(name, table, "class_balanced", **over)
        with task_threads(threads):
            res = spec.run_fold(table, 0)
        out["fit_rows_fold0"] = len(res.extra["datamodule"].idx.fit)
        return res.fit_seconds

    for name, over in (("lr", {}), ("mlp", {}), ("conv1d", {}), ("xgb", {}),
                       ("rf", {}), ("rf", {"max_samples": None})):
        label = name + ("" if not over else " every window")
        one, many = fit_seconds(name, 1, **over), fit_seconds(name, cores, **over)
        out[label] = {"1_thread_s": one, f"{cores}_threads_s": many,
                      "thread_speedup": one / many}
        print(f"  {label:<16} 1 thread {one:6.1f} s | {cores} threads {many:6.1f} s -> "
              f"{one / many:.2f}x from threads (a second process on the other core: "
              f"{cores:.0f}x at best)")
    q, a = out["rf"]["1_thread_s"], out["rf every window"]["1_thread_s"]
    print(f"  forest, a quarter of the windows per tree vs every window: {a / q:.2f}x faster")
    out["plain_loop"] = _plain_loop(table, args.mlp_epochs)
    return out


def _plain_loop(table, epochs: int) -> dict:
    """The MLP for ``epochs`` epochs (no early stopping) through Lightning and through a
    plain loop over the same shuffled batches, on one thread."""
    import torch
    import torch.nn.functional as F

    from navfail.data.datamodules import NavDataModule
    from navfail.data.datasets import train_loader
    from navfail.models.networks import build_net
    from navfail.weighting import sample_weights
    from study.launchers import task_threads

    dm = NavDataModule(table, 0, val_fraction=0.0, weight_fn=lambda c, ctx, y: sample_weights(
        "class_balanced", c, ctx, y))
    dm.setup()
    fit = dm.dataset("fit")
    spec = run_spec("mlp", table, "class_balanced", max_epochs=epochs, patience=0,
                    use_validation=False)
    est = spec.estimator_factory()()
    with task_threads(1):
        t = time.perf_counter()
        est.fit_datamodule(dm)
        lightning = time.perf_counter() - t
        torch.manual_seed(0)
        net = build_net("mlp", n_features=table.features.shape[1], n_channels=0)
        opt = torch.optim.Adam(net.parameters(), lr=1e-3)
        loader = train_loader(fit, 1024, 0)
        t = time.perf_counter()
        for _ in range(epochs):
            for b in loader:
                opt.zero_grad()
                loss = (F.binary_cross_entropy_with_logits(net(b["features"]), b["target"],
                                                           reduction="none")
                        * b["weight"]).mean()
                loss.backward()
                opt.step()
        plain = time.perf_counter() - t
    steps = epochs * len(loader)
    print(f"  MLP {epochs} epochs ({steps} steps of 1,024): Lightning {lightning:.2f} s vs a "
          f"plain loop {plain:.2f} s -> {lightning / plain:.2f}x, "
          f"{1e3 * (lightning - plain) / steps:.2f} ms per step of overhead")
    return {"epochs": epochs, "steps": steps, "lightning_s": lightning, "plain_s": plain,
            "ratio": lightning / plain}
