# @package _global_
# +experiment=planning_horizon for DE at 20 000 evaluations per replan (as +experiment=planning_de,
# whose cell encoding=equal_step, threat_model=robust, target_model=predicted is the 8 km point):
#   python -m metaopt -m +experiment=planning_horizon_de hydra/launcher=parallel
seed: ${scenario_seed}
budget:
  evaluations_per_plan: 20000

hydra:
  sweep:
    dir: sweeps/planning_horizon_de
  sweeper:
    params:
      +optimizer: de
      problem.horizon_m: 6000,12000,null
      scenario_seed: range(1000,1050)
