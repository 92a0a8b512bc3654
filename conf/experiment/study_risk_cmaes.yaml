# @package _global_
# CMA-ES at 20 000 evaluations per replan under problem=paper on the report seeds 1000-1029, with 100
# points per generation (issue 17's equal-evaluation arms; pycma's own work per generation makes a mission
# take 60-80 s at its default 10 points and about 40 s at 100, ten times the other arms', hence 30 seeds):
#   python -m metaopt -m +experiment=study_risk_cmaes hydra/launcher=parallel
defaults:
  - /optimizer: cmaes

seed: ${scenario_seed}
budget:
  evaluations_per_plan: 20000
optimizer:
  population_size: 100

hydra:
  sweep:
    dir: sweeps/study_risk_cmaes
  sweeper:
    params:
      scenario_seed: range(1000,1030)
