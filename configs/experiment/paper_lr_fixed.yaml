# @package _global_
# The paper's cost-sensitive logistic regression (Table 2, "LR CS"):
#   python scripts/train.py experiment=paper_lr_fixed
defaults:
  - override /model: lr
  - override /weighting: fixed
