# Real-coded genetic algorithm (docs/model.md section 11): tournament selection, variation, polynomial
# mutation, elitist survival by the feasibility rules; R restarts side by side.
strategy: ga              # jaxarrival/search/ga.py
population_size: 48       # individuals per restart
generations: 400          # stop rule: generations (the initial population's evaluation is one)
max_evaluations: null     # or evaluations (rounded up to whole chunks)
max_seconds: null         # or search seconds (not reproducible)
stall_generations: null   # or: no gain of stall_tolerance (relative) over this many generations
stall_tolerance: 1.0e-4
restarts: 8               # independent populations evolved in the same call
seed: 0
checkpoint_every: 25      # generations per chunk: a progress line and a checkpoint after each
# Variation: "differential" (default): child = x_b + F (x_r1 - x_r2) with a tournament-selected
# base b, binomially crossed (probability crossover_prob per gene) with the population member it
# replaces; "sbx": simulated-binary crossover (index crossover_eta). Both are followed by
# polynomial mutation. scripts/compare_de.py measured SBX well behind a plain DE on this problem
# (README, "Optimiser"), hence the default.
variation: differential
differential_weight: 0.5  # F
crossover_prob: 0.9       # SBX: pair probability; differential: per-gene crossover rate (CR)
crossover_eta: 15.0       # SBX distribution index
mutation_prob: null       # per gene; null: 1 / number of free parameters
mutation_eta: 20.0        # polynomial-mutation distribution index
# Survival: "one_to_one" (default; needs variation=differential): each child against the member
# it was crossed with (DE's selection), which keeps the population diverse and the restarts in
# agreement; "plus": best P of parents + children (converges faster, more restarts get stuck);
# "comma": elite parents + best children. Measured in README, "Optimiser".
survival: one_to_one
elite: 2                  # parents kept under comma survival
tournament: 2             # tournament size
seed_straight_line: true  # put the straight-line trajectory into every initial population
eval_chunk: 2             # trajectories per vectorised step of the evaluator (memory)
observer_tile: 2048       # observers per step of the evaluator and the polish (memory: bounded by
                          # eval_chunk x segments x observer_tile floats, whatever the population)
polish:
  enabled: true
  steps: 200
  learning_rate: 0.003
  penalty: 1000.0
