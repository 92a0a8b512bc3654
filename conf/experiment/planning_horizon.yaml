# @package _global_
# The planning horizon (issue 9) under problem=paper's other defaults, for IWPA at Table 1, over the 50
# scenario seeds of +experiment=planning (1000-1049); null plans all the way to the aim point (the
# paper). The default, 8 km, is not flown again: it is +experiment=planning's cell encoding=equal_step,
# threat_model=robust, target_model=predicted (the same jobs, bit for bit), and
# benchmarks/run_experiments.py takes it from there. DE: +experiment=planning_horizon_de.
#   python -m metaopt -m +experiment=planning_horizon hydra/launcher=parallel
seed: ${scenario_seed}

hydra:
  sweep:
    dir: sweeps/planning_horizon
  sweeper:
    params:
      +optimizer: iwpa
      problem.horizon_m: 6000,12000,null
      scenario_seed: range(1000,1050)
