# Logistic regression (paper: L2, 1,000 iterations): one linear layer, full-batch
# L-BFGS, L2 matched to scikit-learn's C; 50 epochs x 20 iterations = the cap,
# stopping as soon as L-BFGS converges.
_target_: navfail.models.LightningEstimator
arch: lr
net: {}
C: 1.0
optimizer:
  _target_: torch.optim.LBFGS
  _partial_: true
  lr: 1.0
  max_iter: 20
  history_size: 20
  line_search_fn: strong_wolfe
  tolerance_grad: 1.0e-07
  tolerance_change: 1.0e-09
max_epochs: 50
batch_size: null     # full batch
patience: 0          # no early stopping: trained to convergence
use_validation: false  # trains on every training episode, as the paper
