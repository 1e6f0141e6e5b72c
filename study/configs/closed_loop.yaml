# python -m study.closed_loop                        the whole experiment
# python -m study.closed_loop monitors=[lr] train_seeds=[0] policies=[scale]   a first look
defaults:
  - data: sim_collision
  - model@models.lr: lr          # every model the loop may run, by name
  - model@models.mlp: mlp
  - model@models.xgb: xgb
  - model@models.conv1d: conv1d
  - model@models.rf: rf
  - model@models.rule_clearance: rule_clearance
  - model@models.rule_ttc: rule_ttc
  - paths: default
  - hydra: default
  - _self_

# the product's groups (data, model, weighting, paths, hydra) from the checkout's configs/
hydra:
  searchpath:
    - file://${oc.env:NAVFAIL_ROOT}/configs

task_name: closed_loop
monitors: [lr, mlp, xgb]        # learned monitors: networks or tree ensembles
rules: [rule_clearance, rule_ttc]   # hand rules, run through the same monitor path
train_seeds: [0, 2, 3]          # each: the training data's seed and the model's
eval_seed: 1                    # the episodes every condition drives (no monitor saw them)
heldout_layout_seed: 1000       # maps no monitor trained on (null: seen maps only)
eval_episodes: 300              # episodes of the evaluation dataset (eval_seed)
max_steps: 1000                 # closed-loop time limit (100 s, over twice the nominal
                                # ~44 s to goal); training keeps data.world.max_steps
sensitivity_max_steps: 500      # also on seen maps at this limit, a labelled row (null: no)
threshold: 0.5                  # the monitors' training-time threshold (test metrics)
weightings: [class_balanced, fixed]
weighting_params: {}  # per scheme overrides, e.g. +weighting_params.fixed.lam=1.0
# operating points, chosen on calibration episodes before the test and then frozen
target_fprs: [0.02, 0.05, 0.1, 0.2]   # false-alarm budgets on the calibration episodes
thresholds: [0.5]                      # fixed thresholds of the learned monitors
rule_distances: [0.5, 0.8, 1.0, 1.5]   # the clearance rule's own limits (m)
rule_ttcs: [1.0, 2.0, 3.0, 5.0]        # the time-to-collision rule's own limits (s)
# responses: scale (speed x speed_scale while alerting), stop_rotate, graded (speed falls
# smoothly with the probability), fallback (the primary study's controller drives while
# alerting: a change of path, not of speed); debounce: [on after k ticks above, off
# after m below]
policies: [scale, fallback]
speed_scale: 0.3
debounce: [[1, 1]]
oracle_levels: [3, 2]   # privileged: respond when a collision (3) / a near-miss or worse (2)
                        # lies within the horizon of the nominal controller
success_floors: [0.5, 0.6, 0.7, 0.8, 0.9]   # the verdict's success-rate floors
n_boot: 1000            # bootstrap resamples of the episodes
drive_threads: 0        # threads of the driving (0: this process's share: every core for the
                        # script, one a task in the reproduction); outcomes do not depend on it
adapt:                  # on-policy retraining in the spirit of DAgger (rounds: 0 = off)
  rounds: 0
  model: lr             # the recipe retrained: one of the monitors ...
  weighting: fixed      # ... under one of the weightings ...
  target_fpr: 0.05      # ... at a false-alarm budget chosen on its calibration episodes
  policy: fallback      # the response it is deployed with while collecting
  episodes: 200         # training-seed episodes driven per round
  stride: 3             # a labelled window every stride ticks of each running episode
example_episodes: 3      # evaluation episodes written as ROS 2 bags (MCAP): no monitor and the
                        # verdict's chosen pair (examples/<condition>/), for Foxglove
