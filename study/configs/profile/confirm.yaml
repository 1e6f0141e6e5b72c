# @package _global_
# The confirmation run: the paper's sizes on seeds no calibration, setting or choice of
# this project ever touched (obstacle maps 3-5, episode seed 1; the closed loop's
# monitors trained on seeds 4-6, judged on episode seed 7 and held-out maps 2000),
# fixed before its first run. The report says, claim by claim, whether the published
# verdict (docs/REPRODUCTION.md) holds here too.
profile_name: confirm
seed: 1
layout_seeds: [3, 4, 5]
confirm_against: ${paths.root_dir}/docs/REPRODUCTION.md
analyses:
  closed_loop:
    train_seeds: [4, 5, 6]
    eval_seed: 7
    heldout_layout_seed: 2000
