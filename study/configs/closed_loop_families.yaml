# python -m study.closed_loop --config-name closed_loop_families        the experiment
# python scripts/closed_loop.py --config-name closed_loop_families     the same
# Where a learned monitor pays: hazards a clearance rule cannot see (docs/monitor.md,
# "When does a learned monitor pay?"). Its verdict's rule is the closed_loop_families
# entry of study/claims.yaml, committed with this file before the first evaluation
# episode; study.closed_loop.families says what each step does.
defaults:
  - data: sim_collision          # the collision-inclusive world: C1, and every family's base
  - model@models.xgb: xgb
  - model@models.mlp: mlp
  - model@models.rule_clearance: rule_clearance
  - model@models.rule_ttc: rule_ttc
  - model@models.rule_clearance_window: rule_clearance_window
  - paths: default
  - hydra: default
  - _self_

hydra:
  searchpath:
    - file://${oc.env:NAVFAIL_ROOT}/configs

task_name: closed_loop_families
data:
  windows:
    n_normal: 5000              # normal windows per family table (six tables pooled)
    command: true               # the learned monitors read the commands sent (F3) ...
    history: 50                 # ... and 5 s of history (F4): navfail.features
# each family's hazards (navfail.sim.scenarios.Hazards), from the written calibration
# rule (python scripts/calibrate_sim.py families; docs/simulator.md, "Hazard families")
hazards:
  C1: {}                                                       # today's static world
  C2: {odometry_heading_noise: 0.02, odometry_scale: 0.02}     # control: odometry drift
  F1: {crossers: [1, 1], crosser_speed: [0.5, 0.8], crosser_radius: [0.2, 0.25]}
  F2: {glass_share: 0.05}
  F3: {latency_s: [0.0, 0.4], traction: [0.4, 1.0]}
  F4: {traps: 1, trap_gap: [0.8, 1.2], trap_pockets: false}
families: [C1, C2, F1, F2, F3, F4]
learned: [xgb, mlp]             # learned arms, each under `weighting`
weighting: fixed
weighting_params: {}
rules: [rule_clearance, rule_ttc, rule_clearance_window, rule_ttc_beams, rule_progress]
train_seeds: [0, 2, 3]          # each learned arm: three training seeds ...
train_episodes: 300             # ... on the pooled tables of every family (episodes each)
rounds: 2                       # on-policy rounds (collect with the last monitor, relabel,
round_episodes: 100             #   retrain), training-seed episodes per family and round
round_stride: 3
round_target_fpr: 0.05          # the operating point each round collects with
pilot_seed: 5                   # the headroom gate, before any learned monitor runs
pilot_episodes: 400
pilot_layout_seed: 3000
calibration_seed: 4             # operating points chosen here, then frozen
calibration_episodes: 400
calibration_layout_seed: 2000
eval_seed: 1                    # every evaluation episode judges
eval_episodes: 1500
eval_layout_seed: 1000          # maps no monitor trained on
max_steps: 1000
policy: fallback                # the response while alerting
speed_scale: 0.3
threshold: 0.5
target_fprs: [0.02, 0.05, 0.1, 0.2]     # the learned arms' operating points (offline FPR)
rule_distances: [0.5, 0.8, 1.0, 1.5]    # the clearance rules' limits (m)
rule_ttcs: [1.0, 2.0, 3.0, 5.0]         # the time-to-collision rules' limits (s)
rule_progress: [0.5, 1.0, 1.5, 2.0]     # rule_progress: goal progress over 5 s (m)
oracle_level: 3                 # the privileged oracle answers collisions
example_episodes: 1             # per family, as MCAP: no monitor, the primary rule and arm
drive_threads: 0
