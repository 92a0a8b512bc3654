# @package _global_
# Every optimizer of the study at 20 000 evaluations per replan under problem=paper, on the report seeds
# 1000-1099 (issue 17; the lattice reference at the same budget is +experiment=study_risk_lattice, CMA-ES
# +experiment=study_risk_cmaes):
#   python -m metaopt -m +experiment=study_risk_budget hydra/launcher=parallel
seed: ${scenario_seed}
budget:
  evaluations_per_plan: 20000

hydra:
  sweep:
    dir: sweeps/study_risk_budget
  sweeper:
    params:
      +optimizer: iwpa,wpa,pso,ga,de
      scenario_seed: range(1000,1100)
