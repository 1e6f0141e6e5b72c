# Hand rule: alert while the window's smallest clearance (the clearance channel, or the
# smallest range reading, over the last second) is below distance_m: the clearance rule
# with memory, as a costmap keeps an obstacle it no longer sees. Nothing to train.
_target_: navfail.models.RuleEstimator
arch: rule
rule: clearance_window
distance_m: 0.8
scale_m: 0.5        # the margin's unit: probability = sigmoid((distance_m - clearance) / scale_m)
