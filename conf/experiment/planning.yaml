# @package _global_
# The planning model's factors (issue 9) for IWPA at Table 1 (no evaluation cap, about 175 000
# evaluations per replan): encoding x threat model x target model at the default horizon (8 km), over 50
# scenario seeds that no tuning looked at (1000-1049); everything else is problem=paper's (robust disks
# grow for 10 s, evasive fallback over 5 s):
#   python -m metaopt -m +experiment=planning hydra/launcher=parallel
# DE flies the same cells in +experiment=planning_de (at 20 000 evaluations per replan); the horizon is
# varied on its own in +experiment=planning_horizon and planning_horizon_de.
seed: ${scenario_seed}

hydra:
  sweep:
    dir: sweeps/planning
  sweeper:
    params:
      +optimizer: iwpa
      problem.encoding: equal_step,heading
      problem.threat_model: static,predicted,robust
      problem.target_model: current,predicted
      scenario_seed: range(1000,1050)
