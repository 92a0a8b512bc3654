# @package _global_
# Issue 17's headline arm: IWPA at the paper's Table 1 (200 iterations per replan, no evaluation cap) under
# the default planning model (problem=paper: the risk model, controls encoding, escape fallback) on the
# 200 report seeds 1000-1199:
#   python -m metaopt -m +experiment=study_risk hydra/launcher=parallel
seed: ${scenario_seed}

hydra:
  sweep:
    dir: sweeps/study_risk
  sweeper:
    params:
      +optimizer: iwpa
      scenario_seed: range(1000,1200)
