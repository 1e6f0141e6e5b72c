# python scripts/export.py ckpt=<checkpoint> [threshold=0.5] [out=<file>]
defaults:
  - paths: default
  - hydra: default
  - _self_

task_name: export
ckpt: null        # a best.ckpt / last.ckpt written by scripts/train.py
threshold: null   # null: the threshold the model was trained and evaluated with
out: null         # null: next to the checkpoint, <name>.monitor.pt
