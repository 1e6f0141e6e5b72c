# Your own robot's episode logs (Parquet, schema in docs/logs.md):
#   python scripts/train.py data=logs data.path=my_runs.parquet
#   python scripts/train.py data=logs data.path=logs_folder/   (every *.parquet in it)
# Write one with scripts/import_bag.py (ROS 1 / ROS 2 bags) or
# scripts/simulate.py export=sim.parquet (the simulator as a producer).
defaults:
  - /labels@labels: default   # the paper's label rule (configs/labels/default.yaml)
  - /windows@windows: default # configs/windows/default.yaml
  - _self_

kind: logs
name: logs
path: null                 # required: a .parquet file or a folder of them
clearance_channel: null    # null: the monitor reads clearance_reading when the log has it
v_max: null                # speed context scale (m/s); null: the log's metadata, else its top speed
protocol: group_kfold      # episode-level GroupKFold, as for simulated data
val_fraction: 0.15    # training episodes held out for validation (best epoch, early stopping;
                      # LR (use_validation: false) and the trees train on all, as the paper)
