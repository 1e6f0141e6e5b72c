# Learn-then-Test (navfail.calibration.ltt_threshold):
#   python scripts/train.py calibration=ltt calibration.alpha=0.01 calibration.delta=0.1
# Each fold holds out `fraction` of its training episodes, and sets the alert threshold
# with the fewest alarms at which, with probability at least 1 - delta over the draw of
# those episodes, the missed consequence cost per episode (mean over its windows, as a
# share of the largest cost) is at most alpha: a high-probability guarantee, where
# calibration=crc bounds the expectation.
method: ltt
alpha: 0.01           # the missed-cost risk allowed
delta: 0.1            # the chance that the guarantee fails
loss: missed_cost     # missed_cost | missed_high_severity (near-miss and collision only)
fraction: 0.2         # share of each fold's training episodes held out to calibrate
