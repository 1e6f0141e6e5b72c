# Conformal risk control (navfail.calibration.crc_threshold):
#   python scripts/train.py calibration=crc calibration.alpha=0.01
# Each fold holds out `fraction` of its training episodes, and sets the alert threshold
# with the fewest alarms whose expected missed consequence cost per episode (mean over
# its windows, as a share of the largest cost) is guaranteed <= alpha.
method: crc
alpha: 0.01           # needs at least 1/alpha - 1 calibration episodes
loss: missed_cost     # missed_cost | missed_high_severity (near-miss and collision only)
fraction: 0.2         # share of each fold's training episodes held out to calibrate
