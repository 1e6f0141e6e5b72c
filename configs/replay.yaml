# python scripts/replay.py monitor=<exported .monitor.pt> log=<episode log .parquet, or a bag>
# Writes alerts.csv (one row per tick), replay.json (per-episode summary) and
# figures/<episode>.png into the run folder (docs/logs.md, "Replay").
defaults:
  - bag: default       # how a bag's topics become ticks, when `log` is a bag
  - labels: default    # the label rule, for logs without a severity column
  - paths: default
  - hydra: default
  - _self_

task_name: replay
monitor: null          # a monitor from scripts/export.py: TorchScript, or a tree monitor (.onnx)
log: null              # a .parquet episode log, a folder of them, or a bag / folder of bags
max_figures: 20        # one figure per episode, for the first this many episodes
