# @package _global_
# The study (issue 10): every optimizer that can fly a hundred missions at equal evaluations per replan
# (20 000, a budget each spends in full at its defaults), under problem=paper, on the report seeds
# 1000-1099 (no tuning looked at them; the planning model was tuned on 100-149):
#   python -m metaopt -m +experiment=study_budget hydra/launcher=parallel
# cmaes runs in +experiment=study_cmaes (its population set there), nevergrad in none: see
# docs/results.md for why. IWPA cannot finish its first iteration within 20 000 evaluations.
seed: ${scenario_seed}
budget:
  evaluations_per_plan: 20000

hydra:
  sweep:
    dir: sweeps/study_budget
  sweeper:
    params:
      +optimizer: wpa,iwpa,pso,ga,de
      scenario_seed: range(1000,1100)
