# Lightning's DDP on 2 CPU processes (gloo): each process trains on its share of every
# epoch's batches, gradients are averaged, the safety metrics summed over both. The
# spawned form (ddp_spawn): the plain "ddp" launcher re-runs the whole command for each
# process, which a cross-validation (one fit per fold) cannot do. The fold metrics agree
# with the single-process fit's within the tolerance in docs/training.md, not exactly
# (two processes see each batch pair as one step).
defaults:
  - default
strategy: ddp_spawn
devices: 2
