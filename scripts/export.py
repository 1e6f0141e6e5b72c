"""Export a trained checkpoint as a TorchScript monitor.

    python scripts/export.py ckpt=checkpoints/train/<run>/fold_0/best.ckpt
    python scripts/export.py ckpt=... threshold=0.3 out=monitor.pt
"""

from __future__ import annotations

import hydra
from omegaconf import DictConfig

from navfail.cli import set_project_root

set_project_root(__file__)


@hydra.main(version_base="1.3", config_path="../configs", config_name="export")
def main(cfg: DictConfig) -> str:
    from pathlib import Path

    from navfail.cli import run_validated, write_json
    from navfail.monitor.export import export_monitor

    def go() -> str:
        if not cfg.ckpt:
            raise ValueError("ckpt: give the checkpoint to export, e.g. "
                             "ckpt=checkpoints/train/<run>/fold_0/best.ckpt")
        if cfg.threshold is not None and not 0.0 <= float(cfg.threshold) <= 1.0:
            raise ValueError(f"threshold: must be in [0, 1], got {cfg.threshold}")
        out = Path(cfg.out) if cfg.out else Path(cfg.ckpt).with_suffix(".monitor.pt")
        path = export_monitor(cfg.ckpt, out, cfg.threshold)
        write_json(Path(cfg.paths.output_dir) / "export.json",
                   {"ckpt": str(cfg.ckpt), "monitor": str(path)})
        print(f"monitor written to {path}")
        return str(path)

    return run_validated(go)


if __name__ == "__main__":
    main()
