# python scripts/simulate.py data=sim            (primary study, paper section 3.5)
# python scripts/simulate.py data=sim_collision  (collision-inclusive variant, section 5.11)
# python scripts/simulate.py export=sim.parquet  (also write the episodes as an episode log)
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
