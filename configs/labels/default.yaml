# The paper's label rule: thresholds (m) and the cost of each severity level
# (path deviation, near-miss, collision), for simulated data and episode logs alike.
path_deviation_m: 3.0
near_miss_m: 0.8
collision_m: 0.2
cost_ratio: [1.0, 5.0, 25.0]
