# @package _global_
# IWPA at 20 000 evaluations per replan under the former default planning model (problem=paper_robust:
# worst-case disks grown for 10 s, equal steps, evasive fallback over 5 s) on the report seeds 1000-1099,
# paired with study_risk_budget's IWPA under problem=paper (issue 17):
#   python -m metaopt -m +experiment=study_risk_robust hydra/launcher=parallel
seed: ${scenario_seed}
budget:
  evaluations_per_plan: 20000

hydra:
  sweep:
    dir: sweeps/study_risk_robust
  sweeper:
    params:
      +optimizer: iwpa
      problem: paper_robust
      scenario_seed: range(1000,1100)
