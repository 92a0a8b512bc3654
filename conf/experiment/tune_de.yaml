# @package _global_
# Tune DE's F (optimizer.mutation) and CR (optimizer.recombination) on the plan at t = 0 with Optuna:
#   pip install -e ".[tune]"
#   python -m metaopt -m +experiment=tune_de
# Each trial is one job (one seed) that returns the final objective of the plan (tune.metric), at an
# equal budget of evaluations; Optuna's TPE sampler proposes the next (F, CR). The best pair is printed
# at the end and saved in SWEEP_DIR/optimization_results.yaml. One seed per trial measures one run:
# re-run the best pairs over several seeds (a plain -m sweep) before trusting a difference.
defaults:
  - /optimizer: de
  - override /problem: paper_t0
  - override /hydra/sweeper: optuna

tune:
  metric: objective
budget:
  max_evaluations: 20000
output:
  plots: false

hydra:
  sweep:
    dir: sweeps/tune_de
  sweeper:
    direction: minimize
    study_name: tune_de
    n_trials: 40
    n_jobs: 1            # trials per batch (hydra/launcher=parallel runs a batch in parallel)
    sampler:
      seed: 0
    params:
      optimizer.mutation: interval(0.1, 1.0)   # F <= mutation_max (1.0, used by dithering)
      optimizer.recombination: interval(0.0, 1.0)
