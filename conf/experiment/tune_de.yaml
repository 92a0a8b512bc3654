# @package _global_
# Tune DE's F (optimizer.mutation) and CR (optimizer.recombination) on the plan at t = 0 with Optuna:
#   pip install -e ".[tune]"
#   python -m metaopt -m +experiment=tune_de [hydra/launcher=parallel]
# metaopt's own sweeper (hydra/sweeper=tune, metaopt/app/tuner.py: Optuna's ask-and-tell on current
# Optuna). Each trial is tune.seeds jobs (seeds 0, 1, ..., the same for every trial) at an equal budget
# of evaluations; the trial's value is the mean final objective of the plan over them, and Optuna's TPE
# sampler proposes the next (F, CR). The best pair is printed at the end and saved in
# SWEEP_DIR/optimization_results.yaml; with hydra.sweeper.storage=sqlite:///sweeps/tune_de.db the study
# is kept for optuna-dashboard (optuna-dashboard sqlite:///sweeps/tune_de.db). Every job's files are kept.
defaults:
  - /optimizer: de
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
    dir: sweeps/tune_de
  sweeper:
    direction: minimize
    study_name: tune_de
    n_trials: 40
    n_jobs: 2            # trials asked for at once (hydra/launcher=parallel runs their jobs in parallel)
    sampler: tpe
    sampler_seed: 0
    params:
      optimizer.mutation: interval(0.1, 1.0)   # F <= mutation_max (1.0, used by dithering)
      optimizer.recombination: interval(0.0, 1.0)
