# python scripts/train.py model=mlp weighting=adaptive
# python scripts/train.py -m weighting=none,fixed,adaptive model=lr,mlp
defaults:
  - data: sim
  - model: mlp
  - weighting: adaptive
  - calibration: none  # none | crc | target_fpr: each fold's threshold from held-out episodes
  - trainer: default
  - paths: default
  - hydra: default
  - experiment: null
  - _self_

task_name: train
# run folders say what ran: <time>_<model>_<weighting> (a sweep's: <job number>_<model>_<weighting>)
hydra:
  run:
    dir: ${paths.log_dir}/${task_name}/runs/${now:%Y-%m-%d_%H-%M-%S-%f}_${hydra:runtime.choices.model}_${hydra:runtime.choices.weighting}
  sweep:
    subdir: ${hydra.job.num}_${hydra:runtime.choices.model}_${hydra:runtime.choices.weighting}
seed: 0
fold: null          # null: all folds; an integer in [0, n_folds) runs one
n_folds: 5
threshold: 0.5      # decision threshold for the reported metrics (calibration=none)
protocol: null      # null: group_kfold for simulated data, data.protocol for UCI
ckpt_path: null     # resume an interrupted fit (needs fold=<k>)
tensorboard: true   # one TensorBoard run per fold under <run folder>/tensorboard/fold_<k>
save_checkpoints: true  # each fold's best epoch under checkpoints/train/<run>/fold_<k>/
