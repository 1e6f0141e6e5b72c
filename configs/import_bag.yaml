# python scripts/import_bag.py bags=<bag, or a folder of bags> out=<file.parquet>
# A bag: a rosbag2 folder (sqlite3 or MCAP, with metadata.yaml), a .db3 / .mcap file,
# or a ROS 1 .bag. The rules (alignment, sectors, episodes) are in docs/logs.md.
defaults:
  - bag: default       # topics, tick, beams: configs/bag/default.yaml
  - labels: default
  - paths: default
  - hydra: default
  - _self_

task_name: import_bag
bags: null
out: null
overwrite: false    # replace an existing `out` (atomically)
workers: 1          # bags read at a time, one per worker process (0: one per core); the
                    # log is the same bytes whatever the number
# labels written to the `severity` column: configs/labels/default.yaml
