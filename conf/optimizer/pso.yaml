# Global-best PSO with inertia weight (metaopt/optimizers/pso.py); the usual standard setting.
defaults:
  - /schema/optimizer/pso@_here_
  - _self_

name: pso
swarm_size: 40
max_iterations: 500          # iterations after the initial swarm, when no budget ends the run first
inertia: 0.729               # w (the start value with inertia_schedule=linear; 0.9 is usual then)
inertia_schedule: constant   # constant | linear (Shi and Eberhart's decreasing inertia)
inertia_end: 0.4             # final w of the linear schedule
cognitive: 1.49445           # c1
social: 1.49445              # c2
velocity_clamp: 0.5          # v_max as a fraction of the box width per dimension; null: no clamping
boundary: absorb             # absorb (bound, velocity 0) | clip (bound, velocity kept) | reflect | random
