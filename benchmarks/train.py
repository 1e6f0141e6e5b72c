"""Lightning LR and MLP fit time against scikit-learn's for the same model."""

from __future__ import annotations

import argparse
import time

from benchmarks.common import ROOT, model_estimator, run_spec


def run(args: argparse.Namespace) -> dict:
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
        return model_estimator(name, **over)()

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
        spec = run_spec("mlp", table, "adaptive")
        t0 = time.perf_counter()
        for k in range(5):
            spec.run_fold(table, k)
        out["mlp_5fold_s"] = time.perf_counter() - t0
        print(f"  whole 5-fold MLP x adaptive run (early stopping): {out['mlp_5fold_s']:.1f} s "
              f"(goal < 120 s)")
    return out
