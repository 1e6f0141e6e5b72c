# UCI Wall-Following Robot (SCITOS G5), paper section 5.6. Shipped with the
# package (CC BY 4.0, attribution in navfail/data/uci_wall_following/README.md).
kind: uci
name: uci
path: null          # null: the shipped file; or a path to your own copy
verify: true        # check the published sha256
window: 10
horizon: 5
protocol: stratified  # the paper's; "blocked" is the leak-free alternative
val_fraction: 0.15    # training episodes held out for validation (best epoch, early stopping;
                      # LR (use_validation: false) and the trees train on all, as the paper)
gap: 15               # blocked folds: drop training samples this close to the test block
