# Convex reference (issue 5, docs/convex.md): restricted SOCPs per homotopy class plus sequential convex
# steps give a truly feasible path (upper bound); relaxed SOCPs give a certified lower bound. Clarabel.
defaults:
  - /schema/optimizer/convex@_here_
  - _self_

name: convex
check_points: 9           # 2 x this clearance rows per (segment, threat) pair
minorant_slopes: 6        # affine minorants of r/d per point of a segment (3 points per pair)
minorant_grid: 64         # cells each minorant is certified on
scp_iterations: 5         # sequential convex steps on the best restricted classes (0: none)
scp_classes: 1            # how many of the best restricted classes get them
max_branch_threats: 6     # at most 2^this homotopy classes
clearance_margin_m: 0.01  # the restricted path clears every disk by at least this, metres
bound_safety: 1.0e-6      # relative margin off the relaxation's optimum (solver tolerance)
