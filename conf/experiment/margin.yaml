# @package _global_
# Is the planner model the cause of the shoot-downs? The convex reference (near-optimal plans) flies
# the paper's mission planning around threat disks enlarged by a margin (hits are still checked
# against the true radius), over scenario seeds:
#   python -m metaopt -m +experiment=margin hydra/launcher=parallel
defaults:
  - override /problem: paper_literal   # the paper's planning model exactly

seed: ${scenario_seed}

hydra:
  sweep:
    dir: sweeps/margin
  sweeper:
    params:
      +optimizer: convex
      problem.threat_margin_m: 0,300,600,1000
      scenario_seed: range(10)
