# python scripts/closed_loop.py                 (monitors slow the robot on alert)
# python scripts/closed_loop.py mode=stop_rotate model=lr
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
threshold: 0.5
mode: scale         # scale | stop_rotate
speed_scale: 0.3    # commanded speed factor while the alert is on (mode=scale)
weightings: [class_balanced, fixed, dynamic, adaptive]
weighting_params: {}  # per scheme overrides, e.g. {fixed: {lam: 1.0}}
