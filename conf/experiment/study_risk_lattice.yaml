# @package _global_
# The exhaustive lattice reference at 20 000 evaluations per replan under problem=paper on the report seeds
# 1100-1199 (with study_risk_budget's 1000-1099: all 200 seeds of issue 17's headline):
#   python -m metaopt -m +experiment=study_risk_lattice hydra/launcher=parallel
seed: ${scenario_seed}
budget:
  evaluations_per_plan: 20000

hydra:
  sweep:
    dir: sweeps/study_risk_lattice
  sweeper:
    params:
      +optimizer: lattice
      scenario_seed: range(1100,1200)
