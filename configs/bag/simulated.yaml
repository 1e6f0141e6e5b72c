# The topics of a bag written by `scripts/simulate.py export_bag=...` (navfail.data.sim_recordings.write_bag)
defaults:
  - default
  - _self_

topics:
  cmd: /cmd_vel
  path: /plan
  contact: /bumper
  clearance: /clearance
