"""Export a trained checkpoint as a monitor: TorchScript, ONNX or a torch.export program.

    python scripts/export.py ckpt=checkpoints/train/<run>/fold_0/best.ckpt
    python scripts/export.py ckpt=... threshold=0.3 out=monitor.pt
    python scripts/export.py ckpt=... format=onnx      # -> <ckpt>.monitor.onnx
    python scripts/export.py ckpt=... format=export    # -> <ckpt>.monitor.pt2
    python scripts/export.py ckpt=... out=monitor.pt overwrite=true   # replace a file
"""

from navfail.cli import set_project_root
from navfail.jobs.export import main

set_project_root(__file__)

if __name__ == "__main__":
    main()
