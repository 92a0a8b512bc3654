# The plan at t = 0 of the paper's mission, solved once (for convergence studies, the paper's fig. 6).
defaults:
  - /schema/problem/paper_t0@_here_
  - _self_

name: paper_t0
n_points: 9
yaw_unit: deg
start_heading_constraint: true
normalized: false
kernel: auto
