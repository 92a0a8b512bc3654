# @package _global_
# +experiment=planning's cells for DE at 20 000 evaluations per replan (the budget of
# +experiment=study_budget, where DE was among the best; its default 1000 generations of 50 would take
# two and a half times as long for a study that compares planning models, not budgets):
#   python -m metaopt -m +experiment=planning_de hydra/launcher=parallel
seed: ${scenario_seed}
budget:
  evaluations_per_plan: 20000

hydra:
  sweep:
    dir: sweeps/planning_de
  sweeper:
    params:
      +optimizer: de
      problem.encoding: equal_step,heading,controls
      problem.threat_model: static,predicted,robust,risk
      problem.target_model: current,predicted
      scenario_seed: range(1000,1050)
