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
  plots: null       # the run's figures: null draws them in a single run, not in a sweep's jobs
                    # (python -m metaopt.app.draw SWEEP_DIR draws them later); true or false forces
  plans_shown: 3    # map panels of mission.png (t = 0, ..., the end)
  animation: false  # true: also mission.gif, the mission second by second (matplotlib + Pillow)

hydra:
  job:
    name: metaopt
  help:
    app_name: metaopt
    header: |
      metaopt: fly the paper's UAV mission (or solve one problem) with any registered optimizer.

        python -m metaopt +optimizer=NAME [problem=NAME] [key=value ...]
        python -m metaopt -m +optimizer=wpa,iwpa seed='range(10)' [hydra/launcher=parallel]
        python -m metaopt -m +experiment=paper|ablation|compare
        python -m metaopt.report SWEEP_DIR
    footer: |
      Outputs go to Hydra's run directory (hydra.run.dir=...). A bad name or value exits with status 2
      and one line naming it. Documentation: docs/ (mkdocs serve).
  callbacks:
    progress:
      _target_: metaopt.app.progress.ProgressCallback
