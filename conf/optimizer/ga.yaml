# Real-coded genetic algorithm (MODEL.md section 11): tournament selection, simulated-binary
# crossover, polynomial mutation, elitism, feasibility rules; R restarts side by side.
population_size: 128      # individuals per restart
generations: 250
restarts: 4               # independent populations evolved in the same call
seed: 0
checkpoint_every: 25      # generations per chunk: a progress line and a checkpoint after each
elite: 2                  # best individuals copied unchanged into the next generation
tournament: 2             # tournament size
crossover_prob: 0.9
crossover_eta: 15.0       # SBX distribution index
mutation_prob: null       # per gene; null: 1 / number of free parameters
mutation_eta: 20.0        # polynomial-mutation distribution index
seed_straight_line: true  # put the straight-line trajectory into every initial population
eval_chunk: 2             # trajectories per vectorised step of the evaluator (memory)
polish:
  enabled: true
  steps: 300
  learning_rate: 0.003
  penalty: 1000.0
