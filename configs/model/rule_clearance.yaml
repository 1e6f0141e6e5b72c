# Hand rule: alert while the clearance (the clearance channel, or the smallest range
# reading where the data has none) is below distance_m. Nothing to train; thresholds
# chosen on calibration episodes move the distance. 0.8 m is the near-miss distance of
# the labels (configs/labels/default.yaml).
_target_: navfail.models.RuleEstimator
arch: rule
rule: clearance
distance_m: 0.8
scale_m: 0.5        # the margin's unit: probability = sigmoid((distance_m - clearance) / scale_m)
