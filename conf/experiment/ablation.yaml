# @package _global_
# IWPA's phase-factor ablation on the paper's mission: python -m metaopt -m +experiment=ablation
# (both factors off is WPA). Add e.g. hydra/launcher=parallel to use every core.
defaults:
  - /optimizer: iwpa

hydra:
  sweep:
    dir: sweeps/ablation
  sweeper:
    params:
      optimizer.step_phase: true,false
      optimizer.direction_phase: true,false
      seed: range(10)
