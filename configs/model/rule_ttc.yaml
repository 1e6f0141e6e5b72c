# Hand rule, in the spirit of Nav2's Collision Monitor (approach mode): alert while the
# time to collision is below ttc_s. Time to collision = (clearance - contact_m) / closing
# speed, the closing speed being minus the clearance's trend over the window (m/s),
# capped at ttc_cap_s. 0.2 m is the labels' collision distance; 2 s, Nav2's
# time_before_collision default.
_target_: navfail.models.RuleEstimator
arch: rule
rule: ttc
ttc_s: 2.0
contact_m: 0.2
ttc_cap_s: 10.0
scale_s: 1.0        # probability = sigmoid((ttc_s - time to collision) / scale_s)
