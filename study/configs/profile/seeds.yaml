# @package _global_
# Every table and verdict over obstacle-map seeds 0, 1 and 2, at the paper's sizes
# (docs/REPRODUCTION_SEEDS.md): the footing the verdicts are meant to stand on. A profile,
# not the default, until the reproduction is fast enough to run three seeds in about the
# time of one (docs/scaling.md).
profile_name: seeds
layout_seeds: [0, 1, 2]
