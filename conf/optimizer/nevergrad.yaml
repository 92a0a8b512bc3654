# Any nevergrad optimizer by name through ask and tell (metaopt/optimizers/nevergrad_opt.py).
# Names: python -c "import nevergrad as ng; print(sorted(ng.optimizers.registry))"
defaults:
  - /schema/optimizer/nevergrad@_here_
  - _self_

name: nevergrad
method: NGOpt                # NGOpt | CMA | DE | TwoPointsDE | OnePlusOne | PSO | ... (nevergrad's registry)
num_workers: 10              # candidates asked, then evaluated as one batch, per iteration (1: see docs)
default_evaluations: 10000   # nevergrad's budget when budget.max_evaluations is null
bounds_method: bouncing      # bouncing | clipping | arctan | tanh (ng.p.Array.set_bounds)
infeasible_offset: null      # B in [0, 1e19] in loss = B + violation (infeasible); null: from the first objectives, saturating
