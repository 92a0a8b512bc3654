# @package _global_
# The planning horizon (issue 9) under problem=paper's other defaults, for IWPA (Table 1) and DE (its
# defaults), over the 50 scenario seeds of +experiment=planning (1000-1049); 8 km is the default, null
# plans all the way to the aim point (the paper):
#   python -m metaopt -m +experiment=planning_horizon hydra/launcher=parallel
seed: ${scenario_seed}

hydra:
  sweep:
    dir: sweeps/planning_horizon
  sweeper:
    params:
      +optimizer: iwpa,de
      problem.horizon_m: 6000,8000,12000,null
      scenario_seed: range(1000,1050)
