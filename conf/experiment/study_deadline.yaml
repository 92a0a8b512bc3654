# @package _global_
# The real-time question (issue 10): every optimizer of the study with the same wall-clock deadline per
# replan (0.02 s, no evaluation cap), under problem=paper, on the report seeds 1000-1099:
#   python -m metaopt -m +experiment=study_deadline hydra/launcher=parallel
# Wall clocks depend on the machine and on what else runs: the figures hold for the machine named in
# docs/results.md, two jobs at a time.
seed: ${scenario_seed}
planner:
  deadline_s: 0.02

hydra:
  sweep:
    dir: sweeps/study_deadline
  sweeper:
    params:
      +optimizer: wpa,iwpa,pso,ga,de,cmaes
      scenario_seed: range(1000,1100)
