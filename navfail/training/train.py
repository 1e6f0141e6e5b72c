"""The ``scripts/train.py`` job: k-fold cross-validation of one model x weighting.

Validates everything first (weighting, fold, checkpoint), then per fold: fits,
evaluates on the held-out episodes, logs to TensorBoard (one run per fold),
keeps the best checkpoint, and finally prints mean +/- std over folds and writes
``metrics.json`` in the Hydra run folder.
"""

from __future__ import annotations

import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from navfail.calibration import (
    calibrate,
    check_crc_floor,
    realized_risk,
)
from navfail.checks import ConfigError, Interrupted, check_bool, check_int
from navfail.data.load import load_table
from navfail.files import atomic_write_bytes, write_json, write_text
from navfail.metrics.evaluation import aggregate, evaluate
from navfail.models.checkpoints import read_checkpoint
from navfail.models.factory import TREE_TARGETS, exports_monitor, is_lightning
from navfail.monitor.meta import MonitorMeta
from navfail.report.tensorboard import write_fold_summary
from navfail.report.text import format_cv_table
from navfail.training.monitors import fold_record, save_tree_checkpoint
from navfail.training.runs import table_digest
from navfail.training.spec import RunSpec
from navfail.weighting import Weighting


def _check_fold(fold: Any, n_folds: int) -> list[int]:
    check_int("n_folds", n_folds, low=2)
    if fold is None:
        return list(range(n_folds))
    if isinstance(fold, bool) or not isinstance(fold, int) or not 0 <= fold < n_folds:
        raise ConfigError(f"fold: must be null (all folds) or an integer in [0, {n_folds}), "
                         f"got {fold!r}")
    return [fold]


def _check_checkpoint(path: str | None, arch: str | None, folds: list[int]) -> dict | None:
    """The checkpoint to resume (read once), after the checks that need no data."""
    if path is None:
        return None
    if len(folds) != 1:
        raise ConfigError("ckpt_path: resuming needs one fold, e.g. fold=2 ckpt_path=...")
    if arch is None:
        raise ConfigError("ckpt_path: only Lightning models (lr, mlp, conv1d) resume from a "
                         "checkpoint")
    ck = read_checkpoint(path, "ckpt_path")
    got = (ck.get("hyper_parameters") or {}).get("arch")
    if got != arch:
        raise ConfigError(f"ckpt_path: {path} holds a {got!r} model, but model.arch is {arch!r}")
    return ck


def _check_resume(path: str, ck: dict, now: dict[str, Any], n_inputs: int) -> None:
    """Refuse to resume a checkpoint trained under other settings (it would continue, and
    overwrite, that run's checkpoints with a different experiment), naming each field."""
    hp = ck.get("hyper_parameters") or {}
    meta = MonitorMeta.from_dict(ck.get("navfail") or {}, f"ckpt_path: {path}").to_dict()
    key = "n_channels" if hp.get("arch") == "conv1d" else "n_features"
    if hp.get(key) is not None and int(hp[key]) != n_inputs:
        raise ConfigError(f"ckpt_path: {path} holds a model of {hp[key]} input "
                          f"{key[2:]}, but this data has {n_inputs} (a UCI checkpoint has 20 "
                          "features, a simulated one 21)")
    diff = [f"{k}: checkpoint {meta[k]!r}, now {v!r}" for k, v in now.items()
            if meta[k] != v]
    if diff:
        raise ConfigError(f"ckpt_path: {path} was trained with other settings ("
                          + "; ".join(diff) + "); refusing to resume into that run. Resume "
                          "with its settings, or start a new run without ckpt_path")


def _add_metrics_to_checkpoint(path: str | None, metrics: dict[str, float],
                               calibration: dict | None = None) -> None:
    """Record the fold's test metrics, and a calibrated threshold with its record, in its
    best checkpoint (rewritten atomically); an exported monitor carries both."""
    if not path:
        return
    from navfail.monitor.trees import is_tree_checkpoint, read_tree_checkpoint, set_record

    tree = is_tree_checkpoint(path)
    record = read_tree_checkpoint(path)[1] if tree else None
    ck = None if tree else torch.load(path, map_location="cpu", weights_only=True)
    old = record if tree else ck["navfail"]
    meta = MonitorMeta.from_dict(old, path).replace(
        metrics={k: float(v) for k, v in metrics.items()})
    if calibration is not None:
        meta = meta.replace(threshold=float(calibration["threshold"]), calibration=calibration)
    if tree:
        set_record(path, old | meta.to_dict())
        return
    ck["navfail"] = ck["navfail"] | meta.to_dict()
    atomic_write_bytes(path, lambda buf: torch.save(ck, buf))


def _describe(record: dict) -> str:
    if record["method"] == "crc":
        return (f"CRC alpha {record['alpha']:g}, {record['n_calibration_episodes']} "
                f"calibration episodes, bound {record['bound']:.4f}")
    if record["method"] == "ltt":
        return (f"LTT alpha {record['alpha']:g} with probability {1 - record['delta']:g}, "
                f"{record['n_calibration_episodes']} calibration episodes, p-value "
                f"{record['p_value']:.3g}")
    return (f"FPR <= {record['target_fpr']:g} on {record['n_calibration_episodes']} "
            "calibration episodes")


def train(cfg: DictConfig, weighting: Weighting, cal: dict[str, Any]) -> dict:
    """Run the configured cross-validation under ``weighting`` and the checked
    calibration settings ``cal`` (the job builds both from their config groups:
    :func:`navfail.jobs.train.run`); returns what ``metrics.json`` holds."""
    make_estimator = RunSpec.check(cfg, OmegaConf.to_container(cfg.trainer, resolve=True))
    check_bool("tensorboard", cfg.tensorboard)
    check_bool("save_checkpoints", cfg.save_checkpoints)
    folds = _check_fold(cfg.fold, cfg.n_folds)
    model_cfg = OmegaConf.to_container(cfg.model, resolve=True)
    lightning = is_lightning(model_cfg)
    # a Lightning network, a rule or a tree ensemble: a checkpoint that exports
    tree = model_cfg.get("_target_") in TREE_TARGETS
    monitor = exports_monitor(model_cfg) or tree
    arch = model_cfg.get("arch") if lightning else None
    resume = _check_checkpoint(cfg.ckpt_path, arch, folds)
    data = OmegaConf.to_container(cfg.data, resolve=True)
    table = load_table(data, cfg.seed, cfg.paths.cache_dir)
    spec = RunSpec.build(data=str(data.get("name", data.get("kind", "data"))), table=table,
                         model=HydraConfig.get().runtime.choices.get("model", arch or "model"),
                         model_cfg=model_cfg, scheme=weighting.scheme,
                         params=weighting.params, protocol=cfg.protocol,
                         n_folds=cfg.n_folds, cal_fraction=cal.get("fraction", 0.0),
                         threshold=cfg.threshold, seed=cfg.seed)
    protocol, model_name = spec.protocol, spec.model
    if resume is not None:
        n_inputs = table.raw.shape[2] if arch == "conv1d" else table.features.shape[1]
        _check_resume(cfg.ckpt_path, resume, {"weighting": spec.weighting, "data": spec.data,
                                      "data_fingerprint": table.info.get("data_fingerprint"),
                                      "fold": folds[0], "seed": cfg.seed,
                                      "model": model_name, "n_folds": cfg.n_folds,
                                      "protocol": protocol}, n_inputs)
    if cal["method"] == "crc":  # an alpha the calibration size cannot certify: before work
        for k in folds:
            idx = spec.fold_indices(table, k)
            check_crc_floor(cal["alpha"], len(np.unique(table.group[idx.calibration])),
                            f" (fold {k})", "; raise calibration.fraction or the number of "
                            "episodes")
    out_dir = Path(HydraConfig.get().runtime.output_dir)
    # a multirun job folder is <sweep time>/<job number>_<model>_<weighting>: keep both
    run_name = f"{out_dir.parent.name}_{out_dir.name}" \
        if out_dir.name.split("_")[0].isdigit() else out_dir.name
    ckpt_root = Path(cfg.paths.checkpoint_dir) / cfg.task_name / run_name
    if cfg.ckpt_path is None and cfg.save_checkpoints:
        # another run with the same run-folder name (hydra.run.dir=.../run twice) left its
        # checkpoints here: never replace them, take the next free name
        base, n = ckpt_root, 1
        while ckpt_root.exists() and any(ckpt_root.iterdir()):
            n += 1
            ckpt_root = base.with_name(f"{base.name}-{n}")
        if n > 1:
            print(f"checkpoints: {base} holds another run's; this run's go to {ckpt_root}")
    hparams = {"model": model_name, "weighting": weighting.scheme,
               "data": data.get("name", "?"), "seed": cfg.seed, "threshold": cfg.threshold,
               **{f"w_{k}": v for k, v in weighting.params.items()}}

    results = []
    t_start = time.perf_counter()
    for k in folds:
        tb_dir = out_dir / "tensorboard" / f"fold_{k}"

        def fit_kwargs(dm, k=k, tb_dir=tb_dir):
            if not monitor or tree:  # a tree's checkpoint is written after its fit
                return {}
            logger = False
            if lightning and cfg.tensorboard:
                from lightning.pytorch.loggers import TensorBoardLogger

                logger = TensorBoardLogger(str(tb_dir.parent), name="", version=tb_dir.name,
                                           default_hp_metric=False)
            record, scalers = fold_record(spec, dm)
            meta = record.to_dict() | {"scalers": scalers.to_dict()}
            # resuming writes on in the checkpoint's own folder, so the best score and
            # files recorded before the interruption carry over
            ckpt_dir = (str(Path(cfg.ckpt_path).parent) if cfg.ckpt_path
                        else str(ckpt_root / f"fold_{k}"))
            return {"logger": logger, "navfail_meta": meta, "ckpt_path": cfg.ckpt_path,
                    "checkpoint_dir": ckpt_dir if cfg.save_checkpoints else None}

        try:
            res = spec.run_fold(table, k, make_estimator, fit_kwargs=fit_kwargs)
        except Interrupted as e:
            done = ", ".join(str(r["fold"]) for r in results) or "none"
            overrides = [o for o in HydraConfig.get().overrides.task
                         if not o.startswith(("fold=", "ckpt_path="))]
            how = (f"Resume with: python scripts/train.py {' '.join(overrides)} fold={k} "
                   f"ckpt_path={e.checkpoint}" if e.checkpoint else
                   "No checkpoint to resume from: run the fold again")
            raise Interrupted(f"fold {k}: {e}. Folds finished: {done}; metrics.json not "
                              f"written. {how}", e.exit_code, e.checkpoint) from None
        threshold, record = float(cfg.threshold), None
        if cal["method"] != "none":
            ci = res.extra["cal_idx"]
            record = calibrate(cal, res.extra["cal_proba"], table.target[ci], table.cost[ci],
                               table.group[ci], table.levels)
            threshold = float(record["threshold"])
            res.metrics = evaluate(res.proba, res.target, res.cost, threshold, table.levels) | {
                "latency_ms_per_sample": res.metrics["latency_ms_per_sample"]}
        m = res.metrics
        if record is not None and threshold >= 1.0:  # said once per fold, before its line
            if "alpha" in record:
                never = realized_risk(res.extra["cal_proba"], table.cost[ci],
                                      table.group[ci], 2.0, record.get("loss", "missed_cost"),
                                      table.levels)
                why = (f"calibration.alpha {record['alpha']:g} is at or above the risk of "
                       f"never alerting ({never:.4f} on the calibration episodes)")
            else:
                why = f"calibration.target_fpr {record.get('target_fpr')} allows no alarm"
            print(f"fold {k}: {why}: the threshold is 1 and this fold's monitor never "
                  "alerts; lower calibration.alpha, or use calibration=target_fpr",
                  flush=True)
        print(f"fold {k} (of 0-{cfg.n_folds - 1}): fit {res.fit_seconds:.1f} s, "
              f"HSR {m['hsr']:.3f}, "
              f"CDR {m['cdr']:.3f}, FPR {m['fpr']:.3f}, missed cost {m['missed_cost']:.0f}"
              + (f", threshold {threshold:.4f} ({_describe(record)})" if record else ""),
              flush=True)
        if cfg.tensorboard:
            write_fold_summary(str(tb_dir), res.proba, res.target, res.cost, threshold,
                               hparams, m, table.levels.high_severity)
        est = res.extra["estimator"]
        saved = getattr(est, "best_checkpoint_", None)
        if tree and cfg.save_checkpoints:  # a tree estimator's fit writes no file
            saved = save_tree_checkpoint(spec, res, ckpt_root / f"fold_{k}")
        _add_metrics_to_checkpoint(saved, m, record)
        results.append({"fold": k, **m, "threshold": threshold, "calibration": record,
                        "fit_seconds": res.fit_seconds,
                        "n_test": len(res.target), "checkpoint": saved})
    per_fold = [{k: v for k, v in r.items() if isinstance(v, float)} for r in results]
    summary = {"model": model_name, "weighting": weighting._asdict(), "data": data.get("name"),
               "protocol": protocol, "seed": cfg.seed, "threshold": cfg.threshold,
               "n_folds": cfg.n_folds,
               "calibration": cal, "spec": asdict(spec),
               "run_key": spec.key(table_digest(table)), "folds": results,
               "aggregate": aggregate(per_fold),
               "wall_time_s": time.perf_counter() - t_start,
               "n_samples": len(table), "table_info": table.info}
    table_text = format_cv_table(summary)
    print(table_text)
    write_json(out_dir / "metrics.json", summary)
    write_text(out_dir / "summary.md", f"```\n{table_text}\n```\n")  # the console's table
    print(f"run folder: {out_dir}")
    saved = [r for r in results if r["checkpoint"]]
    if saved:  # Lightning models, rules and tree ensembles
        where = f"checkpoints: {Path(saved[0]['checkpoint']).parent.parent} (fold_<k>/" \
                f"{Path(saved[0]['checkpoint']).name})"
        exportable = table.info.get("feature_config") is not None
        loud = [r for r in saved if r["threshold"] < 1.0]
        if not exportable:  # the UCI recording: no channels, so no monitor to export
            print(f"{where}; not exportable: trained on {data.get('name')} data, which has no "
                  "monitor channels (only simulated data or episode logs export)")
        elif not loud:
            print(f"{where}; no fold's monitor can alert (threshold >= 1), so none is "
                  "exported without allow_silent=true")
        else:
            print(f"{where}; export with scripts/export.py ckpt={loud[0]['checkpoint']}")
    return summary


