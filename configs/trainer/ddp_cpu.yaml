# Lightning's DDP on 2 CPU processes (gloo): each process trains on every other batch of
# half the batch size (a step of both sees batch_size samples, as one process does),
# gradients are averaged, the safety metrics summed over both. The
# spawned form (ddp_spawn): the plain "ddp" launcher re-runs the whole command for each
# process, which a cross-validation (one fit per fold) cannot do. The fold metrics agree
# with the single-process fit's within the tolerances in docs/scaling.md, not exactly
# (each process shuffles and sums in its own order).
defaults:
  - default
  - _self_
strategy: ddp_spawn
devices: 2
