# Small temporal CNN over the raw (standardised) windows (beyond the paper)
_target_: navfail.models.LightningEstimator
arch: conv1d
net:
  width: 32
  kernel_size: 3
optimizer:
  _target_: torch.optim.Adam
  _partial_: true
  lr: 0.001
  weight_decay: 0.0
max_epochs: 60
batch_size: 1024
patience: 8
