# @package _global_
# CMA-ES beside +experiment=study_budget (same budget and model). pycma's own work per generation
# dominates here: its default population (10 at D = 9) needs 2 000 generations for 20 000 evaluations,
# about 1.2 s per replan; with 100 per generation (200 generations) it is still about ten times the
# other optimizers' time per replan, so CMA-ES flies the first 30 report seeds only.
#   python -m metaopt -m +experiment=study_cmaes hydra/launcher=parallel
defaults:
  - /optimizer: cmaes

seed: ${scenario_seed}
budget:
  evaluations_per_plan: 20000
optimizer:
  population_size: 100

hydra:
  sweep:
    dir: sweeps/study_cmaes
  sweeper:
    params:
      scenario_seed: range(1000,1030)
