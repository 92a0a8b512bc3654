# CMA-ES run by pycma through ask and tell, restarted with IPOP until the budget is spent
# (metaopt/optimizers/cmaes.py); pycma's defaults otherwise.
defaults:
  - /schema/optimizer/cmaes@_here_
  - _self_

name: cmaes
population_size: null        # lambda; null: pycma's 4 + floor(3 ln D)
sigma0: 0.25                 # initial step size, a fraction of the box width per coordinate
x0: uniform                  # initial mean: uniform (random point of the box) | center
max_iterations: null         # generations of each run (pycma's maxiter); null: pycma's 100 + 150 (D+3)^2 / sqrt(lambda)
active: true                 # pycma's active covariance update (CMA_active)
restarts: null               # at most this many IPOP restarts; null: until the budget is spent (none without a budget)
incpopsize: 2                # the population's factor at each restart (pycma's incpopsize)
