# @package _global_
# WPA and IWPA at the paper's Table 1 (200 iterations per replan, no evaluation cap) under the default
# planning model (problem=paper) and under the paper's own (problem=paper_literal), on the report seeds
# 1000-1099: the issue-9 target and the paper's claims (issue 10, section 3):
#   python -m metaopt -m +experiment=study_table1 hydra/launcher=parallel
seed: ${scenario_seed}

hydra:
  sweep:
    dir: sweeps/study_table1
  sweeper:
    params:
      +optimizer: wpa,iwpa
      problem: paper,paper_literal
      scenario_seed: range(1000,1100)
