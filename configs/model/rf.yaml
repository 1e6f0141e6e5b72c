# Random forest, paper 4.1: 300 trees, depth 12. Each tree grows on a bootstrap draw of
# a quarter of the training windows (max_samples), not of all of them: 2.9x faster to
# fit, AUROC 0.9863 against 0.9874 on fold 0 of the primary dataset (docs/deviations.md)
_target_: navfail.models.RandomForestEstimator
n_estimators: 300
max_depth: 12
max_samples: 0.25
n_jobs: -1
