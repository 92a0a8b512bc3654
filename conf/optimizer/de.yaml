# Differential evolution (metaopt/optimizers/de.py); Storn and Price's classic setting.
defaults:
  - /schema/optimizer/de@_here_
  - _self_

name: de
population_size: 50
max_iterations: 1000         # generations after the initial population
strategy: rand1bin           # rand1bin | best1bin | currenttobest1bin
mutation: 0.5                # F (the lower end of its range when dithering)
dither: none                 # none | generation | individual: F ~ U(mutation, mutation_max)
mutation_max: 1.0
recombination: 0.9           # CR
boundary: random             # random (redraw, as scipy) | clip | midpoint (halfway to the bound)
vectorized: true             # one batch per generation; false: trial by trial (immediate updating)
