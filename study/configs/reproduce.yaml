# python -m study.reproduce                      the whole paper (default profile)
# python -m study.reproduce analysis=ablation    one analysis
# python -m study.reproduce profile=quick        every analysis on a small dataset
# python -m study.reproduce profile=seeds        every table over map seeds 0-2 (or layout_seeds=[...])
# python -m study.reproduce profile=confirm      the verdicts again on untouched seeds
# python -m study.reproduce analysis=logs data.logs.path=robot.parquet   your own logs
# python -m study.reproduce launcher=ray launcher.address=auto   on a Ray cluster
# python -m study.reproduce launcher=submitit launcher.slurm_partition=cpu   on SLURM
defaults:
  - data@data.sim: sim
  - data@data.sim_collision: sim_collision
  - data@data.uci: uci
  - data@data.logs: logs    # your episode logs: analysis=logs data.logs.path=<file>
  - model@models.lr: lr
  - model@models.mlp: mlp
  - model@models.conv1d: conv1d
  - model@models.rf: rf
  - model@models.xgb: xgb
  - model@models.rule_clearance: rule_clearance   # hand rules: rows beside every model's
  - model@models.rule_ttc: rule_ttc
  - model@models.rule_deviation: rule_deviation
  - model@models.rule_any: rule_any
  - model@models.rule_clearance_window: rule_clearance_window   # the families' rule with memory
  - weighting@weightings.none: none            # weighting defaults: the same files as train
  - weighting@weightings.class_balanced: class_balanced
  - weighting@weightings.fixed: fixed
  - weighting@weightings.dynamic: dynamic
  - weighting@weightings.adaptive: adaptive
  - launcher: local     # where the tasks run: local | ray | submitit (configs/launcher/)
  - paths: default
  - hydra: default
  - _self_
  - profile: default   # after _self_: a profile overrides the settings below

# the product's groups (data, model, weighting, paths, hydra) from the checkout's configs/
hydra:
  searchpath:
    - file://${oc.env:NAVFAIL_ROOT}/configs

task_name: reproduce
seed: 0
n_folds: 5
layout_seeds: []    # e.g. [0, 1, 2]: every map-dependent analysis on each obstacle-map seed,
                    # merged into mean +/- std across seeds (docs/REPRODUCTION_SEEDS.md)
confirm_against: null   # a published REPRODUCTION.md: say per claim whether its verdict
                        # holds here too (profile=confirm sets it)
analysis: all       # all | report (assemble stored results) | a name | a list of names
optional_analyses: [families]   # left out of `all` (their own budget): run by name
force: false        # recompute the chosen analyses even if stored
publish: false      # also write docs/REPRODUCTION.md and docs/figures/reproduction/

analyses:
  cal_fraction: 0.2            # nested calibration share of each training fold (4.4)
  rules: [rule_clearance, rule_ttc, rule_deviation, rule_any]   # rows in every table
  models:
    models: [lr, rf, xgb, mlp, conv1d]
  uci:
    models: [lr, rf, xgb, mlp]
  sensitivity:
    model: lr
    lambdas: [0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0]
    cost_ratios: [[1, 2, 5], [1, 3, 10], [1, 5, 25], [1, 10, 100]]
  matched_fpr:
    fprs: [0.333]              # the paper's Table 5 operating point, beside 'own'
  frontier:
    models: [lr]
    fprs: [0.1, 0.2, 0.3, 0.5]
  paired:
    n_boot: 2000
  robustness:
    scales: [0.5, 0.75, 1.0, 1.25, 1.5]
  collision:
    model: lr
  closed_loop:                 # overrides of configs/closed_loop.yaml (its other settings)
    policies: [scale, fallback]   # slowing down, and changing the path; the calibrated
    thresholds: []                # budgets only: the reproduction's loop near five minutes
    adapt: {rounds: 3}            # on-policy retraining of the fixed LR at FPR 0.05
  families: {}                 # overrides of closed_loop_families.yaml (analysis=families)
  scenarios:
    layout_seeds: [0, 1, 2]   # headline figures as mean +/- std over these map draws
    weightings: [class_balanced, fixed, dynamic, adaptive]
    tree_model: xgb
    variants:                 # each changes the default data config at layout seed 0
      per_episode_maps: {layouts: per_episode}
      sensed: {sensing: sensed}
      old_controller_sensed:  # the maps, walls and controller before the shared-maps scenario, beam-only sensing
        layouts: per_episode
        sensing: sensed
        world: {walls: true}
        controller: {front_half_angle_deg: 50.0, slow_dist: 1.5, k_rep: 2.0}
        scenarios: {drift: {drift_rate: 0.02}, drift_noisy: {drift_rate: 0.02}}
        windows: {feature_noise_sigma: 0.1}
  unseen_maps:
    models: [lr, xgb]
    weightings: [class_balanced, fixed, adaptive]
  deployment:                 # the guarantees as scripts/train.py deploys them, per tick
    model: lr
    weightings: [class_balanced, fixed]
    seeds: [0, 1, 2, 3, 4]    # training seeds (calibration draws) x the folds
    alphas: [0.01, 0.02, 0.05]
    methods: [crc, ltt]
    delta: 0.1
    loss: missed_cost
  tuned_threshold:            # the sceptic's baseline (set before its first run)
    weighting: fixed          # the weighted loss set against log-loss training
    fp_cost: 1.0              # a false alarm costs as much as the cheapest failure it could
                              # have been: a path deviation (label cost 1)
    rule: rule_clearance      # the hand rule at the same false-positive rate
  logs:                       # only with data.logs.path (`all` skips it without one)
    models: [lr, xgb, mlp]
    weightings: [class_balanced, fixed, dynamic, adaptive]
    guarantees:               # conformal risk control on the log's episodes
      alphas: [0.005, 0.01, 0.02, 0.05]
      losses: [missed_cost, missed_high_severity]
      n_splits: 200
      cal_share: 0.5
      ltt_delta: 0.1          # and Learn-then-Test beside it
  guarantees:                 # conformal risk control over random episode splits
    runs:                     # cross-validations shared with the other analyses
      - {model: lr, weightings: [class_balanced, fixed, dynamic, adaptive]}
      - {model: xgb, weightings: [class_balanced, fixed, dynamic, adaptive]}
      - {model: mlp, weightings: [class_balanced, fixed, dynamic, adaptive]}
      - {model: rf, weightings: [class_balanced, fixed]}
      - {model: conv1d, weightings: [class_balanced, fixed]}
    alphas: [0.005, 0.01, 0.02, 0.05]
    losses: [missed_cost, missed_high_severity]
    n_splits: 200
    cal_share: 0.5            # share of the test episodes that calibrates on each split
    ltt_delta: 0.1            # Learn-then-Test beside CRC: risk <= alpha w.p. >= 1 - delta
