# The optimiser of a traffic run (traffic=FILE; docs/traffic.md), chosen for it unless the
# command line names another: CMA-ES (jaxarrival/search/cmaes.py) at parameterization.order, over
# one route's vector at a time (night.design=rounds: its ground track and each type's heights, 25
# free parameters for a route of 3 types at order 6) or the whole night's (night.design=joint).
# The budget: what the 10-minute target allows on a 2-core machine (docs/traffic.md section 7).
strategy: cmaes
population_size: 24       # lambda per restart (Hansen's default: 13 for D = 25, 16 for D = 75)
restarts: 2               # side by side; each restarts in place when it stalls
generations: null
max_evaluations: 12000    # rounds: each route's first search (a later round's: night.refine_share
                          # of it); joint: night evaluations in all
max_seconds: null
stall_generations: null
stall_tolerance: 1.0e-4
seed: 0
checkpoint_every: 25
seed_straight_line: false
sigma0: 0.25
mean_low: 0.2
mean_high: 0.8
restart_in_place: true
restart_stall_generations: null
tol_fun: null
tol_x: null
population_growth: 1
max_population_size: null
eval_chunk: 2
observer_tile: 2048
polish:
  enabled: false
  steps: 200
  learning_rate: 0.003
  penalty: 1000.0
