# @package _global_
# Tune one of IWPA's factors, the step factor C (optimizer.step_factor, on a log scale), on the plan at
# t = 0 with Optuna, at an equal budget of evaluations:
#   pip install -e ".[tune]"
#   python -m metaopt -m +experiment=tune_iwpa
# As tune_de.yaml: metaopt's sweeper (hydra/sweeper=tune), the mean over tune.seeds seeds per trial.
defaults:
  - /optimizer: iwpa
  - override /problem: paper_t0
  - override /hydra/sweeper: tune

tune:
  metric: objective
  seeds: 3
  aggregate: mean
budget:
  max_evaluations: 20000

hydra:
  sweep:
    dir: sweeps/tune_iwpa
  sweeper:
    direction: minimize
    study_name: tune_iwpa
    n_trials: 30
    n_jobs: 2
    sampler: tpe
    sampler_seed: 0
    params:
      optimizer.step_factor: tag(log, interval(1.0, 1000.0))
