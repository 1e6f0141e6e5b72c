# Hand rule: alert while the path deviation is above deviation_m; 1.5 m is half the
# labels' path-deviation distance (3 m, configs/labels/default.yaml).
_target_: navfail.models.RuleEstimator
arch: rule
rule: deviation
deviation_m: 1.5
scale_m: 0.5        # probability = sigmoid((deviation - deviation_m) / scale_m)
