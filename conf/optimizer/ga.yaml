# Real-coded GA with Deb's operators (metaopt/optimizers/ga.py); pymoo's GA defaults.
defaults:
  - /schema/optimizer/ga@_here_
  - _self_

name: ga
population_size: 100         # also the number of offspring per generation
max_iterations: 500          # generations after the initial population
tournament_size: 2           # binary tournament under the constraint ranking
crossover_prob: 0.9          # probability that a pair is crossed (SBX)
crossover_eta: 15.0          # eta_c
crossover_gene_prob: 0.5     # probability that SBX acts on a gene of a crossed pair
mutation_eta: 20.0           # eta_m (polynomial mutation)
mutation_gene_prob: null     # per gene; null means 1/D
survival: plus               # plus: (mu + lambda) | generational (with elites)
elites: 1                    # best parents kept by generational survival
