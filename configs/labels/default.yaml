# The paper's label rule and thresholds, applied to a log's channels.
path_deviation_m: 3.0
near_miss_m: 0.8
collision_m: 0.2
cost_ratio: [1.0, 5.0, 25.0]
