# @package _global_
# The exhaustive lattice reference at 20 000 evaluations per replan under problem=paper on the 200 report
# seeds 1000-1199 (issue 17's headline arms; its seeds 1000-1099 pair with study_risk_budget's arms):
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
      scenario_seed: range(1000,1200)
