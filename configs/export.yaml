# python scripts/export.py ckpt=<checkpoint> [threshold=0.5] [out=<file>] [format=onnx]
defaults:
  - paths: default
  - hydra: default
  - _self_

task_name: export
ckpt: null        # a best.ckpt / last.ckpt written by scripts/train.py
threshold: null   # null: the threshold the model was trained and evaluated with
out: null         # null: next to the checkpoint, <name>.monitor.pt / .onnx / .pt2
format: torchscript  # torchscript | onnx (ONNX Runtime) | export (torch.export, .pt2)
overwrite: false  # replace an existing `out` (atomically); never the checkpoint itself
