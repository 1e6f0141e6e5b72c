# Random forest, paper 4.1: 300 trees, depth 12
_target_: navfail.models.RandomForestEstimator
n_estimators: 300
max_depth: 12
n_jobs: -1
