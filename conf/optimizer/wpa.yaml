# Wolf Pack Algorithm, the paper's Table 1 (docs/problem.md sections 7 and 9).
defaults:
  - /schema/optimizer/wpa@_here_
  - _self_

name: wpa
pack_size: 100          # n
scout_factor: 4.0       # alpha
wander_directions: 10   # h
max_wander: 30          # W_T_max
distance_factor: 0.01   # omega (500 in the original WPA publications)
step_factor: 100.0      # C (1000 in the original WPA publications)
renewal_factor: 6.0     # beta
max_iterations: 200     # k_max
max_summons: 10
max_run_steps: 50
direction_mode: paper   # paper (eq. 12, all moves on one line) | random
step_phase: false
direction_phase: false
direction_phase_form: scaled
