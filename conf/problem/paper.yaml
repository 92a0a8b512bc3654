# The paper's mission (docs/problem.md section 1), flown under receding horizon control with the planning model
# that measured best on the tuning seeds (docs/results.md, "Planning models"): threats extrapolated at
# their velocity with each disk grown by how far a turning enemy can stray within the next 10 s, aim
# at where the target can be had in range, plan 8 km ahead in equal steps, and fly an evasive
# manoeuvre whenever the plan would enter a grown disk within 5 s. problem=paper_literal is the paper.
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
threat_model: robust            # static (paper) | predicted | robust
robust_horizon_s: 10.0          # robust disks stop growing after this plan time; null: never
target_model: predicted         # current (paper) | predicted
horizon_m: 8000.0               # metres toward the aim point; null: all the way (paper)
encoding: equal_step            # equal_step (paper) | heading
heading_step_m: 1000.0          # step of the heading encoding, metres
fallback: evasive               # none (paper) | evasive
fallback_horizon_s: 5.0         # window of the evasive fallback, seconds
fallback_threat_model: null     # model of the fallback's check; null: the planning model
threat_margin_m: 0.0            # added to threat radii when planning (not when checking hits); 0 = paper
warm_start: false               # start each search from the previous plan
controls_step_s: 2.0            # seconds each turn command of the controls encoding is held
risk_samples: 48                # risk model: sampled futures per threat and replan
risk_horizon_s: 15.0            # risk model: seconds of plan time checked
risk_bound: 0.1                 # risk model: largest estimated hit probability of a plan
risk_weight_s: 0.0              # controls under risk: seconds of objective per unit of hit probability
