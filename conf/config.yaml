# Primary config of `python -m metaopt`. Select an optimizer with +optimizer=NAME.
defaults:
  - metaopt_schema
  - problem: paper
  - _self_

seed: 0             # optimizer randomness (one stream per replan is spawned from it)
scenario_seed: 0    # enemy manoeuvres, independent of the optimizer (common random numbers)
constraint_rule: feasibility   # feasibility (Deb's rules) | death (the paper's literal +inf)
resume: false       # skip jobs whose directory already holds a result.json of the same config

budget:             # per replan; null means no limit (the optimizer's own k_max then ends it)
  max_evaluations: null
  max_iterations: null
  max_seconds: null
  evaluations_per_plan: null   # the same as max_evaluations, under the name the comparison sweeps use

planner:
  deadline_s: null  # wall-clock budget of each replan; null keeps the paper's behaviour

reference:
  lower_bound: false  # true: the convex lower bound of every replan goes into plans.csv (docs/convex.md)

output:
  plots: true
  plans_shown: 3    # panels of mission.png (t = 0, ..., terminal)

hydra:
  job:
    name: metaopt
  callbacks:
    progress:
      _target_: metaopt.sweep.ProgressCallback
