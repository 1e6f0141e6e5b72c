# @package _global_
# The paper's sizes: 2,000 + 600 simulated episodes, 300 trees, five folds.
profile_name: default
