# XGBoost, paper 4.1: 300 trees, depth 6, learning rate 0.1; positive-class
# scaling under weighting=class_balanced
_target_: navfail.models.XGBoostEstimator
n_estimators: 300
max_depth: 6
learning_rate: 0.1
n_jobs: -1
