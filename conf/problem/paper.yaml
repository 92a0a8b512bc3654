# The paper's mission (SPEC section 1), flown under receding horizon control.
defaults:
  - /schema/problem/paper@_here_
  - _self_

name: paper
n_points: 9                     # D, stations per plan
control_period_s: 1.0
max_time_s: 300.0
yaw_unit: deg                   # deg (paper) | rad
start_heading_constraint: true  # false restores the paper (no limit on the first turn)
normalized: false               # lengths / |ST| and turns / limit in the objective
kernel: auto                    # auto | numba | numpy
threat_margin_m: 0.0            # added to threat radii when planning (not when checking hits); 0 = paper
