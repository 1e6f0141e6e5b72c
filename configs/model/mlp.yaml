# MLP 128-64-32, ReLU, early stopping on 15 % of the training episodes (paper 4.1)
_target_: navfail.models.LightningEstimator
arch: mlp
net:
  hidden: [128, 64, 32]
  dropout: 0.0
optimizer:
  _target_: torch.optim.Adam
  _partial_: true
  lr: 0.001
  weight_decay: 0.0
max_epochs: 100
batch_size: 1024
patience: 10
