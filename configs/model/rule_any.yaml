# Hand rule: alert while any of the clearance, time-to-collision and deviation rules
# does, each at its own limit (the largest of their margins: a threshold chosen on
# calibration episodes shifts all three limits by the same margin).
_target_: navfail.models.RuleEstimator
arch: rule
rule: any
distance_m: 0.8
ttc_s: 2.0
deviation_m: 1.5
contact_m: 0.2
ttc_cap_s: 10.0
scale_m: 0.5
scale_s: 1.0
