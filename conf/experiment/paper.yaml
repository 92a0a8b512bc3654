# @package _global_
# The paper's comparison as the paper ran it: WPA and IWPA at Table 1 (200 iterations per replan, no
# evaluation cap), over scenario seeds (the optimizer seed follows the scenario seed):
#   python -m metaopt -m +experiment=paper hydra/launcher=parallel
# then: python -m metaopt.report sweeps/paper
defaults:
  - override /problem: paper_literal   # the paper's planning model exactly

seed: ${scenario_seed}

hydra:
  sweep:
    dir: sweeps/paper
  sweeper:
    params:
      +optimizer: wpa,iwpa
      scenario_seed: range(10)
