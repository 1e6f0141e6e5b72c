# @package _global_
# Every analysis end to end in about a minute: a few hundred episodes, few trees,
# short training. For tests and a first look, not for conclusions.
profile_name: quick
optional_analyses: []   # the quick profile runs every analysis, the families too
n_folds: 3
data:
  sim:
    n_episodes: 240
    windows: {n_normal: 2500}
  sim_collision:
    n_episodes: 150
models:
  rf: {n_estimators: 10, max_depth: 6}
  xgb: {n_estimators: 10}
  mlp: {max_epochs: 3, patience: 2}
  conv1d: {max_epochs: 2, patience: 1}
  lr: {max_epochs: 5}
analyses:
  uci:
    models: [lr, xgb]   # the UCI verdict reads LR; XGBoost keeps a tree in the table
  sensitivity:
    lambdas: [0.0, 2.0, 4.0]
    cost_ratios: [[1, 2, 5], [1, 5, 25]]
  robustness:
    scales: [0.5, 1.0, 1.5]
  paired:
    n_boot: 200
  families:                   # every family on a few dozen episodes, seeds of its own
    train_seeds: [10]
    train_episodes: 40
    rounds: 1
    round_episodes: 10
    pilot_seed: 15
    pilot_episodes: 20
    pilot_layout_seed: 13000
    calibration_seed: 14
    calibration_episodes: 20
    calibration_layout_seed: 12000
    eval_seed: 11
    eval_episodes: 30
    eval_layout_seed: 11000
    max_steps: 600
    data: {windows: {n_normal: 2000}}
    example_episodes: 1
  closed_loop:
    eval_episodes: 12
    monitors: [lr, xgb]
    train_seeds: [0]
    max_steps: 600              # shorter limits: the quick loop's ticks are its cost
    sensitivity_max_steps: 300
    weightings: [class_balanced, fixed]
    target_fprs: [0.1]
    thresholds: []
    policies: [scale]
    debounce: [[1, 1]]
    rule_distances: [0.8]
    rule_ttcs: [2.0]
    oracle_levels: [3]
    success_floors: [0.5, 0.8]
    n_boot: 200
    adapt: {rounds: 1, episodes: 6, stride: 5}
  scenarios:
    layout_seeds: [0, 1]
    weightings: [class_balanced, fixed]
    variants:
      sensed: {sensing: sensed}
  unseen_maps:
    models: [lr]
    weightings: [class_balanced]
  deployment:
    seeds: [0, 1]
    alphas: [0.05]            # 32 calibration episodes certify nothing below 1/33
  guarantees:
    runs:
      - {model: lr, weightings: [class_balanced, fixed]}
    n_splits: 100
