defaults:
  - default
accelerator: gpu
deterministic: false
