# Random forest, paper 4.1: 300 trees, depth 12. Each tree grows on a bootstrap draw of
# at most 12,000 training windows (max_samples; a quarter of a fold of the primary
# dataset), not of all of them: about 3x faster to fit there, while smaller tables (UCI)
# draw every window as before (docs/deviations.md). max_samples=null: every window.
_target_: navfail.models.RandomForestEstimator
n_estimators: 300
max_depth: 12
max_samples: 12000
n_jobs: -1
