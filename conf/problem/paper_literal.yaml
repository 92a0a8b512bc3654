# The paper's mission under the paper's planning model exactly (docs/problem.md sections 1-6): every plan holds the
# threats where they are, heads for the target's current position, reaches all the way to it in the
# equal-step encoding, and is flown as it is (no fallback). UAV0 still turns like an aircraft in flight.
defaults:
  - /schema/problem/paper_literal@_here_
  - _self_

name: paper_literal
n_points: 9                     # D, stations per plan
control_period_s: 1.0
max_time_s: 300.0
yaw_unit: deg                   # deg (paper) | rad
start_heading_constraint: true  # false restores the paper (no limit on the first turn)
normalized: false               # lengths / |ST| and turns / limit in the objective
kernel: auto                    # auto | numba | numpy
threat_model: static            # static | predicted | robust | risk
target_model: current           # current | predicted
horizon_m: null                 # metres toward the aim point; null: all the way
encoding: equal_step            # equal_step | heading | controls
heading_step_m: 1000.0          # step of the heading encoding, metres
fallback: none                  # none | evasive | escape
fallback_horizon_s: 10.0        # window of the evasive fallback, seconds
fallback_threat_model: null     # model of the fallback's check; null: the planning model
robust_horizon_s: null          # robust disks stop growing after this plan time; null: never
threat_margin_m: 0.0            # added to threat radii when planning (not when checking hits)
warm_start: false               # start each search from the previous plan
controls_step_s: 2.0            # seconds each turn command of the controls encoding is held
risk_samples: 48                # risk model: sampled futures per threat and replan
risk_horizon_s: 15.0            # risk model: seconds of plan time checked
risk_bound: 0.1                 # risk model: largest estimated hit probability of a plan
risk_weight_s: 0.0              # controls under risk: seconds of objective per unit of hit probability
