# @package _global_
# Every optimizer on the paper's mission at equal evaluation budgets per replan, over scenario seeds
# (common random numbers: every optimizer meets the same enemies; the optimizer seed follows the
# scenario seed, so that the plans at t = 0, where the enemies have not moved yet, are independent runs):
#   python -m metaopt -m +experiment=compare hydra/launcher=parallel
# then: python -m metaopt.report sweeps/compare
# 20 000 evaluations per replan is a budget every optimizer spends in full with its default parameters
# (the report's "evaluations / replan" column shows it); larger budgets are not equal at the defaults,
# since PSO, GA and DE stop at their own max_iterations (20 040, 50 100 and 50 050 evaluations) and WPA
# at k_max = 200 (about 98 000). IWPA's direction phase spends more than 20 000 evaluations in its first
# iteration, so at this budget IWPA is cut short in iteration 1: the price of its schedule, not a bug.
defaults:
  - override /problem: paper_literal   # the paper's planning model exactly

seed: ${scenario_seed}
budget:
  evaluations_per_plan: 20000

hydra:
  sweep:
    dir: sweeps/compare
  sweeper:
    params:
      +optimizer: wpa,iwpa,pso,ga,de,convex
      scenario_seed: range(10)
