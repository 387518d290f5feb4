# Plain differential evolution DE/rand/1/bin (jaxarrival/search/de.py): the reference the GA and
# CMA-ES are measured against (scripts/bench_search.py).
strategy: de
population_size: 48
restarts: 8
generations: null
max_evaluations: 64000
max_seconds: null
stall_generations: null
stall_tolerance: 1.0e-4
seed: 0
checkpoint_every: 50
seed_straight_line: true
differential_weight: 0.5  # F
crossover_prob: 0.9       # CR
eval_chunk: 2
observer_tile: 2048
polish:
  enabled: false
  steps: 200
  learning_rate: 0.003
  penalty: 1000.0
