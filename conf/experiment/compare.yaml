# @package _global_
# Every optimizer on the paper's mission at equal evaluation budgets per replan, over scenario seeds
# (common random numbers: every optimizer meets the same enemies; the optimizer seed follows the
# scenario seed, so that the plans at t = 0, where the enemies have not moved yet, are independent runs):
#   python -m metaopt -m +experiment=compare hydra/launcher=parallel
# then: python -m metaopt.report sweeps/compare
# 20 000 is a tight budget; 100 000 is about what WPA uses by itself at Table 1 (k_max = 200 still ends
# WPA and IWPA when they reach it first: the report's "evaluations / replan" column shows what each used).
seed: ${scenario_seed}

hydra:
  sweep:
    dir: sweeps/compare
  sweeper:
    params:
      +optimizer: wpa,iwpa,pso,ga,de,convex
      budget.evaluations_per_plan: 20000,100000
      scenario_seed: range(10)
