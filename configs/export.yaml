# python scripts/export.py ckpt=<checkpoint> [threshold=0.5] [out=<file>] [format=onnx]
defaults:
  - paths: default
  - hydra: default
  - _self_

task_name: export
ckpt: null        # a best.ckpt / last.ckpt written by scripts/train.py
threshold: null   # null: the threshold the model was trained and evaluated with
out: null         # null: next to the checkpoint, <name>.monitor.pt / .onnx / .pt2
format: null      # torchscript | onnx (ONNX Runtime) | export (torch.export, .pt2); null:
                  # onnx for a tree checkpoint (its only format), torchscript otherwise
overwrite: false  # replace an existing `out` (atomically); never the checkpoint itself
allow_silent: false  # export a monitor that can never alert (threshold >= 1: it fails open)
