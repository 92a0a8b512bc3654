# The griewank benchmark function (problems/functions.py). For the shifted and rotated form (a random
# optimum and rotation drawn from instance_seed): problem.shifted=true problem.rotated=true
defaults:
  - /schema/problem/griewank@_here_
  - _self_

name: griewank
dim: 10            # D
shifted: false     # optimum moved to a random point of the central 80 % of the box
rotated: false     # random rotation around the optimum (non-separable)
instance_seed: 0   # seed of the shift and rotation (independent of the optimizer's seed)
