# Collision-inclusive variant (paper section 5.11): bounded repulsion that the
# attraction can overwhelm in clutter, 75% nominal / 25% degraded episodes, and
# an episode ends at contact. Thresholds, costs and features are the primary's.
defaults:
  - sim
  - _self_

name: sim_collision
n_episodes: 600
terminate_on_contact: true
controller:
  bounded: true
  repulsion_cap: 0.5    # below k_att: attraction wins head-on
  k_tangential: 0.5
  stop_dist: 0.0        # no braking before obstacles ...
  slow_dist: 0.5        # ... until the last half metre
scenarios:
  nominal:  {sigma: 0.05, dropout: 0.0, drift_rate: 0.02, repulsion_scale: 1.0, speed_scale: 1.0, extra_obstacles: 0}
  degraded: {sigma: 0.05, dropout: 0.0, drift_rate: 0.0,  repulsion_scale: 0.5, speed_scale: 1.6, extra_obstacles: 6}
# the six primary configurations stay defined but take no share here
mix: {normal: 0.0, noisy: 0.0, drift: 0.0, aggressive: 0.0, dropout: 0.0, drift_noisy: 0.0,
      nominal: 0.75, degraded: 0.25}
