# @package _global_
# The planning model's factors (issues 9 and 17) for IWPA at Table 1 (no evaluation cap): encoding x
# threat model x target model at the default horizon (8 km), over 50 scenario seeds that no tuning looked
# at (1000-1049); everything else is problem=paper's (robust disks grow for 10 s; the risk model's 48
# samples over 15 s, bound 0.1; the escape fallback over 8 s). The controls encoding ignores the target
# model and the horizon (it minimises time to the target's prediction), so its two target cells are
# replicates. docs/results.md's planning part was measured before the controls and risk levels, under
# the evasive fallback over 5 s:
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
      problem.encoding: equal_step,heading,controls
      problem.threat_model: static,predicted,robust,risk
      problem.target_model: current,predicted
      scenario_seed: range(1000,1050)
