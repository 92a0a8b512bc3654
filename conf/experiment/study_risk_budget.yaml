# @package _global_
# Every optimizer of the study and the exhaustive lattice reference at 20 000 evaluations per replan under
# problem=paper, on the report seeds 1000-1099 (issue 17):
#   python -m metaopt -m +experiment=study_risk_budget hydra/launcher=parallel
seed: ${scenario_seed}
budget:
  evaluations_per_plan: 20000

hydra:
  sweep:
    dir: sweeps/study_risk_budget
  sweeper:
    params:
      +optimizer: iwpa,wpa,pso,ga,de,cmaes,lattice
      scenario_seed: range(1000,1100)
