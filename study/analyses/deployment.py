"""Beyond the paper: conformal risk control and Learn-then-Test as deployed, and the risk
a monitor that scores every tick sees.

Section 16 checks the guarantees on the cross-validation's pooled windows: stride 3, the
normal class subsampled. A deployed monitor scores every tick, and its threshold comes
from ``scripts/train.py calibration=crc`` (or ``ltt``): the model trains on the fold's
fit partition, :func:`navfail.calibration.calibrate` sets the threshold on the held-out
calibration episodes' windows, and the test fold is scored once. This analysis takes
that path itself (the same ``run_fold`` and ``calibrate`` calls), for every fold and
every training seed of ``seeds`` (each seed draws other calibration episodes and another
initialisation), and measures on each deployment's test episodes:

- the window-level risk (the quantity calibrated: stride 3, normals subsampled);
- the *tick-level* risk: every window of the test episodes at stride 1, nothing
  subsampled, as the monitor meets them;

once with the threshold calibrated as ``train.py`` does (on the stride-3 windows), and
once calibrated on the calibration episodes' ticks. Each guarantee is about one fixed
quantity: CRC bounds the mean risk over deployments by alpha, Learn-then-Test bounds the
share of deployments whose risk exceeds alpha by delta.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from navfail.calibration import calibrate, check_calibration, check_crc_floor, realized_risk
from navfail.checks import ConfigError
from navfail.data.table import FeatureTable
from study.analyses.context import Context
from study.analyses.tables import cell, row, table

#: Where the threshold is calibrated: the stride-3 windows (as ``train.py``) or the ticks.
CALIBRATED_ON = ("windows", "ticks")
METRICS = ["deployments", "risk_windows_mean", "risk_ticks_mean", "risk_ticks_se",
           "exceed_windows", "exceed_ticks", "risk_no_alert_ticks", "fpr_ticks_mean",
           "hsr_ticks_mean", "threshold_mean"]


def _tick_scores(est: Any, dm: Any, ticks: FeatureTable, mask: np.ndarray) -> np.ndarray:
    if est.input_kind != "features":
        raise ConfigError(f"analyses.deployment.model: reads {est.input_kind!r} inputs; "
                          "allowed: a model of the 21 features (lr, mlp, rf, xgb)")
    x = dm.feature_scaler.transform(ticks.features[mask])
    return np.asarray(est.predict_proba(x)[:, 1], dtype=np.float64)


def deployment(ctx: Context) -> dict[str, Any]:
    """Every fold and training seed: the ``train.py`` calibration path, its realised risk
    on the test fold's windows and ticks."""
    a = ctx.analysis["deployment"]
    t = ctx.table("sim")
    key = "sim[ticks]"
    ctx.derived_data[key] = {**ctx.cfg["data"]["sim"], "windows": {
        **ctx.cfg["data"]["sim"]["windows"], "stride": 1, "n_normal": None}}
    ticks = ctx.table(key)
    model, frac = str(a["model"]), float(ctx.analysis["cal_fraction"])
    alphas, methods = [float(x) for x in a["alphas"]], list(a["methods"])
    cfgs = {(m, al): check_calibration({"method": m, "alpha": al, "loss": a["loss"],
                                        "fraction": frac,
                                        **({"delta": float(a["delta"])} if m == "ltt"
                                           else {})})
            for m in methods for al in alphas}
    specs = {(w, int(seed)): ctx.spec("sim", model, w, cal_fraction=frac).replace(
        seed=int(seed)) for w in a["weightings"] for seed in a["seeds"]}
    if "crc" in methods:  # every fold's calibration size, before the first fit
        for (w, seed), spec in specs.items():
            for k in range(spec.n_folds):
                n = len(np.unique(t.group[spec.fold_indices(t, k).calibration]))
                check_crc_floor(min(alphas), n, f" (analyses.deployment: {w}, seed {seed}, "
                                f"fold {k})", "; raise analyses.cal_fraction")
    got: dict[tuple, dict[str, list[float]]] = {}
    for w in a["weightings"]:
        for seed in a["seeds"]:
            spec = specs[(w, int(seed))]
            factory = spec.estimator_factory()
            for k in range(spec.n_folds):
                res = spec.run_fold(t, k, factory)
                est, dm = res.extra["estimator"], res.extra["datamodule"]
                ci, ti = res.extra["cal_idx"], res.test_idx
                mc = np.isin(ticks.group, np.unique(t.group[ci]))
                mt = np.isin(ticks.group, np.unique(t.group[ti]))
                pc, pt = _tick_scores(est, dm, ticks, mc), _tick_scores(est, dm, ticks, mt)
                yt = ticks.target[mt].astype(np.int64)
                ct, gt = ticks.cost[mt], ticks.group[mt]
                high = (yt == 1) & (ct >= t.levels.high_severity)
                for (m, al), cfg in cfgs.items():
                    thr = {"windows": calibrate(cfg, res.extra["cal_proba"], t.target[ci],
                                                t.cost[ci], t.group[ci], t.levels),
                           "ticks": calibrate(cfg, pc, ticks.target[mc], ticks.cost[mc],
                                              ticks.group[mc], ticks.levels)}
                    for on, rec in thr.items():
                        th = float(rec["threshold"])
                        d = got.setdefault((w, m, al, on), {n: [] for n in (
                            "risk_windows", "risk_ticks", "fpr_ticks", "hsr_ticks",
                            "threshold", "risk_no_alert_ticks")})
                        d["risk_windows"].append(realized_risk(
                            res.proba, res.cost, t.group[ti], th, cfg["loss"], t.levels))
                        d["risk_ticks"].append(realized_risk(pt, ct, gt, th, cfg["loss"],
                                                            ticks.levels))
                        d["fpr_ticks"].append(float((pt[yt == 0] >= th).mean()))
                        d["hsr_ticks"].append(float((pt[high] >= th).mean()))
                        d["threshold"].append(th)
                        d["risk_no_alert_ticks"].append(realized_risk(
                            pt, ct, gt, np.inf, cfg["loss"], ticks.levels))
    records, rows = [], []
    for (w, m, al, on), d in got.items():
        rw, rt = np.array(d["risk_windows"]), np.array(d["risk_ticks"])
        rec = {"weighting": w, "method": m, "alpha": al, "calibrated_on": on,
               "deployments": len(rt), "risk_windows_mean": float(rw.mean()),
               "risk_ticks_mean": float(rt.mean()),
               "risk_ticks_se": float(rt.std(ddof=1) / np.sqrt(len(rt))),
               "exceed_windows": float((rw > al).mean()),
               "exceed_ticks": float((rt > al).mean()),
               "fpr_ticks_mean": float(np.mean(d["fpr_ticks"])),
               "hsr_ticks_mean": float(np.mean(d["hsr_ticks"])),
               "threshold_mean": float(np.mean(d["threshold"])),
               "risk_no_alert_ticks": float(np.mean(d["risk_no_alert_ticks"]))}
        records.append(rec)
        rows.append(row({"weighting": w, "method": m, "alpha": f"{al:g}",
                         "calibrated_on": on}, {k: cell(rec[k]) for k in METRICS}))
    n_ticks = len(ticks)
    return {"tables": {"deployment": table(
        f"Guarantees as deployed: scripts/train.py calibration=crc|ltt ({model}), every fold "
        f"and training seed, risk on the test fold's windows and on its ticks",
        ["weighting", "method", "alpha", "calibrated_on"], METRICS, rows,
        f"Each deployment trains on a fold's fit partition, sets its threshold on the "
        f"held-out calibration episodes ({frac:g} of the training episodes) and is scored "
        f"once on the test fold: {len(a['seeds'])} training seeds x {ctx.n_folds} folds. "
        f"calibrated_on windows: on the calibration episodes' stride-3 windows with the "
        f"normals subsampled, as scripts/train.py does; ticks: on every tick of the same "
        f"episodes. risk_windows: the realised risk ({a['loss']}) on the test fold's "
        f"stride-3 windows; risk_ticks: on every tick of its episodes ({n_ticks:,} ticks in "
        f"all), as a monitor scoring each tick meets them; risk_ticks_se: the standard "
        f"error of that mean over deployments, as if they were independent (they share "
        f"test folds and training episodes, so it understates the spread). exceed_*: the "
        f"share of deployments whose risk exceeds alpha (CRC bounds the mean by alpha, "
        f"Learn-then-Test the exceeding share by delta = {float(a['delta']):g}). "
        f"risk_no_alert_ticks: the per-tick risk of never alerting (an alpha above it is "
        f"met by silence). fpr/hsr_ticks: per tick.", data=t)},
        "facts": {"model": model, "delta": float(a["delta"]), "records": records,
                  "ticks": n_ticks}}
