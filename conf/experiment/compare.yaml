# @package _global_
# Every optimizer on the paper's mission at the same evaluation budget per replan, over scenario seeds
# (common random numbers: every optimizer meets the same enemies):
#   python -m metaopt -m +experiment=compare hydra/launcher=parallel
# then: python -m metaopt.report sweeps/compare
budget:
  evaluations_per_plan: 20000

hydra:
  sweep:
    dir: sweeps/compare
  sweeper:
    params:
      +optimizer: wpa,iwpa,pso,ga,de,convex
      scenario_seed: range(10)
