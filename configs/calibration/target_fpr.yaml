# The lowest threshold whose false-positive rate on held-out calibration episodes is at
# most target_fpr (navfail.calibration.threshold_for_fpr).
method: target_fpr
target_fpr: 0.1
fraction: 0.2
