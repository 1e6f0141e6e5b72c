# Primary simulated study (paper section 3.5). Paper values where the paper gives
# one; the controller's gains were calibrated (docs/simulator.md) so that the
# dataset lands in the paper's regime. Label thresholds are the paper's.
defaults:
  - /labels@labels: default     # configs/labels/default.yaml
  - /windows@windows: default   # configs/windows/default.yaml
  - _self_

kind: sim
name: sim
n_episodes: 2000
cache: true
# obstacle maps: per_episode (a new map every episode), shared (n_layouts maps drawn
# from layout_seed, independent of the episode seed), fixed (one map);
# the default rule is in docs/simulator.md ("Layouts")
layouts: shared
n_layouts: 100
layout_seed: 0
# paper: proximity features from a noisy clearance channel, near-miss from the true
# clearance (section 3.6); sensed: beams only, near-miss only where a beam sees it
sensing: paper
protocol: group_kfold   # group_kfold (by episode, the paper's) | layout_kfold (unseen maps)
val_fraction: 0.15    # training episodes held out for validation (best epoch, early stopping;
                      # LR (use_validation: false) and the trees train on all, as the paper)
terminate_on_contact: false
world:
  arena_size: 20.0
  start: [1.0, 1.0]
  goal: [19.0, 19.0]
  n_obstacles: 8
  radius_min: 0.3
  radius_max: 1.2
  keepout: 2.0          # obstacle surfaces stay this far from start and goal
  goal_tolerance: 0.5
  max_steps: 500
  dt: 0.1
  walls: false          # true: walls are obstacles for the rays and for the labels alike
robot:
  v_max: 1.5
  a_max: 1.0            # m/s^2
  omega_max: 2.0        # rad/s
  alpha_max: 4.0        # rad/s^2
sensors:
  angles_deg: [-90.0, -45.0, 0.0, 45.0, 90.0]
  max_range: 5.0
  clearance_sigma: 0.1  # clearance-channel noise: max(this, the configuration's sigma)
controller:
  k_att: 1.0            # attraction (unit vector to the goal, scaled)
  k_rep: 2.5            # repulsion k (1/r - 1/d0) / r^2 per sensed range r < d0
  k_tangential: 1.0     # vortex share of the repulsion (escapes local minima)
  influence: 2.5        # d0, metres
  k_heading: 2.0        # omega = k_heading * heading error
  cruise: 0.4           # cruise speed as a fraction of v_max
  slow_dist: 2.25       # front range below which speed is reduced ...
  stop_dist: 0.3        # ... to zero at this range
  front_half_angle_deg: 90.0  # "front" = every beam within this bearing (all five)
  bounded: false        # cap the repulsive magnitude (collision variant)
  repulsion_cap: 2.0
  drift_noise: 0.02     # random-walk part of the drift perturbation, rad/s/sqrt(s)
scenarios:
  normal:      {sigma: 0.05, dropout: 0.0, drift_rate: 0.0,  repulsion_scale: 1.0, speed_scale: 1.0, extra_obstacles: 0}
  noisy:       {sigma: 0.15, dropout: 0.0, drift_rate: 0.0,  repulsion_scale: 1.0, speed_scale: 1.0, extra_obstacles: 0}
  drift:       {sigma: 0.05, dropout: 0.0, drift_rate: 0.015, repulsion_scale: 1.0, speed_scale: 1.0, extra_obstacles: 0}
  aggressive:  {sigma: 0.05, dropout: 0.0, drift_rate: 0.0,  repulsion_scale: 0.3, speed_scale: 1.0, extra_obstacles: 0}
  dropout:     {sigma: 0.05, dropout: 0.3, drift_rate: 0.0,  repulsion_scale: 1.0, speed_scale: 1.0, extra_obstacles: 0}
  drift_noisy: {sigma: 0.15, dropout: 0.0, drift_rate: 0.015, repulsion_scale: 1.0, speed_scale: 1.0, extra_obstacles: 0}
mix: {normal: 0.40, noisy: 0.10, drift: 0.15, aggressive: 0.15, dropout: 0.10, drift_noisy: 0.10}
