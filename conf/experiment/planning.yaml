# @package _global_
# The planning model's factors (issue 9): encoding x threat model x target model at the default horizon
# (8 km), for IWPA and DE each at its own defaults (IWPA: Table 1, about 175 000 evaluations per replan;
# DE: 1000 generations of 50, about 50 000), over 50 scenario seeds that no tuning looked at
# (1000-1049); everything else is problem=paper's (robust disks grow for 10 s, evasive fallback over 5 s):
#   python -m metaopt -m +experiment=planning hydra/launcher=parallel
# then: python -m metaopt.report sweeps/planning
# The horizon is varied on its own in +experiment=planning_horizon.
seed: ${scenario_seed}

hydra:
  sweep:
    dir: sweeps/planning
  sweeper:
    params:
      +optimizer: iwpa,de
      problem.encoding: equal_step,heading
      problem.threat_model: static,predicted,robust
      problem.target_model: current,predicted
      scenario_seed: range(1000,1050)
