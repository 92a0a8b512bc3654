# Local parallel sweeps through Hydra's joblib launcher: `python -m metaopt -m hydra/launcher=parallel ...`.
defaults:
  - joblib

n_jobs: -1   # one worker per core
