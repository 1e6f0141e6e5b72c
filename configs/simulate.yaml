# python scripts/simulate.py data=sim            (primary study, paper section 3.5)
# python scripts/simulate.py data=sim_collision  (collision-inclusive variant, section 5.11)
# python scripts/simulate.py export=sim.parquet  (also write the episodes as an episode log)
# python scripts/simulate.py export_bag=demo_bag  (also as a ROS 2 bag, a stand-in for a robot's)
defaults:
  - data: sim
  - paths: default
  - hydra: default
  - _self_

task_name: simulate
seed: 0
# simulate even if a valid cache exists (the new result replaces it)
force: false
# write the episodes as an episode log (Parquet, docs/logs.md) to this file
export: null
overwrite: false  # replace an existing export file (atomically)
# write the episodes as one ROS 2 bag (a folder; storage mcap or sqlite3; ros1: a .bag
# file) with /odom 20 Hz, /scan, /cmd_vel, /clearance, /bumper, /plan (docs/logs.md)
export_bag: null
export_bag_storage: mcap
