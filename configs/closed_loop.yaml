# python scripts/closed_loop.py                 every condition under every policy
# python scripts/closed_loop.py policies=[scale] debounce=[[1,1]] model=lr
defaults:
  - data: sim_collision
  - model: mlp
  - paths: default
  - hydra: default
  - _self_

task_name: closed_loop
seed: 0             # training data seed
eval_seed: 1        # the episodes every condition drives (unseen by the monitors)
n_episodes: 300     # of the evaluation dataset
threshold: 0.5      # the monitors' training-time threshold (their reported test metrics)
weightings: [class_balanced, fixed, dynamic, adaptive]
weighting_params: {}  # per scheme overrides, e.g. +weighting_params.fixed.lam=1.0
# operating points, chosen on calibration episodes before the test and then frozen
target_fprs: [0.02, 0.05, 0.1, 0.2]   # false-alarm budgets on the calibration episodes
thresholds: [0.5]                      # fixed thresholds (the paper's 0.5)
# responses: scale (speed x speed_scale while alerting), stop_rotate, graded (speed falls
# smoothly with the probability), fallback (the primary study's controller drives while
# alerting: a change of path, not of speed); debounce: [on after k ticks above, off
# after m below]
policies: [scale, stop_rotate, graded, fallback]
speed_scale: 0.3
debounce: [[1, 1], [3, 5]]
rule_distances: [0.5, 0.8, 1.0, 1.5]   # rule monitor: slow while the clearance < d (m)
oracle_levels: [1, 2]   # privileged upper bound: slow when a failure of this level or worse
                        # (1 any failure, the monitors' target; 2 near-miss or collision)
                        # lies within the horizon
goal_tolerance: 0.05                   # verdict: goal rate within this of no monitor
