"""``scripts/export.py``: a trained checkpoint as a monitor (TorchScript, ONNX, ``.pt2``)."""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from navfail.checks import ConfigError, check_bool, check_choice, check_path, check_threshold
from navfail.jobs import hydra_job


@hydra_job("export")
def main(cfg: DictConfig) -> str:
    from navfail.files import write_json
    from navfail.training.export import SUFFIX, export_monitor

    if not cfg.ckpt:
        raise ConfigError("ckpt: give the checkpoint to export, e.g. "
                          "ckpt=checkpoints/train/<run>/fold_0/best.ckpt")
    check_path("ckpt", cfg.ckpt)
    if cfg.out:
        check_path("out", cfg.out)
    if cfg.threshold is not None:
        check_threshold(cfg.threshold)
    check_choice("format", cfg.format, SUFFIX)
    check_bool("overwrite", cfg.overwrite)
    out = Path(cfg.out) if cfg.out else Path(cfg.ckpt).with_suffix(SUFFIX[cfg.format])
    want = SUFFIX[cfg.format].rsplit(".", 1)[-1]
    if out.suffix != f".{want}":
        raise ConfigError(f"out: a {cfg.format} monitor file ends in .{want}, got {out}")
    path = export_monitor(cfg.ckpt, out, cfg.threshold, cfg.format, overwrite=cfg.overwrite)
    write_json(Path(cfg.paths.output_dir) / "export.json",
               {"ckpt": str(cfg.ckpt), "monitor": str(path), "format": cfg.format})
    print(f"monitor written to {path}")
    return str(path)
