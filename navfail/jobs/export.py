"""``scripts/export.py``: a trained checkpoint as a monitor (TorchScript, ONNX, ``.pt2``)."""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from navfail.checks import ConfigError, check_bool, check_choice, check_path, check_threshold
from navfail.jobs import hydra_job


@hydra_job("export")
def main(cfg: DictConfig) -> str:
    from navfail.files import write_json
    from navfail.training.export import SUFFIX, default_format, export_monitor

    if not cfg.ckpt:
        raise ConfigError("ckpt: give the checkpoint to export, e.g. "
                          "ckpt=checkpoints/train/<run>/fold_0/best.ckpt")
    check_path("ckpt", cfg.ckpt)
    if cfg.out:
        check_path("out", cfg.out)
    if cfg.threshold is not None:
        check_threshold(cfg.threshold)
    fmt = default_format(cfg.ckpt) if cfg.format is None else cfg.format
    check_choice("format", fmt, SUFFIX)
    check_bool("overwrite", cfg.overwrite)
    check_bool("allow_silent", cfg.allow_silent)
    out = Path(cfg.out) if cfg.out else _beside(Path(cfg.ckpt), SUFFIX[fmt])
    want = SUFFIX[fmt].rsplit(".", 1)[-1]
    if out.suffix != f".{want}":
        raise ConfigError(f"out: a {fmt} monitor file ends in .{want}, got {out}")
    path = export_monitor(cfg.ckpt, out, cfg.threshold, fmt, overwrite=cfg.overwrite,
                          allow_silent=cfg.allow_silent)
    write_json(Path(cfg.paths.output_dir) / "export.json",
               {"ckpt": str(cfg.ckpt), "monitor": str(path), "format": fmt})
    print(f"monitor written to {path}")
    return str(path)


def _beside(ckpt: Path, suffix: str) -> Path:
    """``<run>/fold_0/best.ckpt`` -> ``best.monitor.pt``; ``best.trees.onnx`` ->
    ``best.monitor.onnx`` (the checkpoint's whole suffix replaced)."""
    name = ckpt.name.removesuffix(".trees.onnx") if ckpt.name.endswith(".trees.onnx") \
        else ckpt.stem
    return ckpt.with_name(name + suffix)
