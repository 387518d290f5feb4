# Multilevel CMA-ES (jaxarrival/search/refine.py): the search starts at parameterization.order and
# refines the route's order by order_step up to max_order, each level going on, exactly, from the
# routes of the one before (degree elevation); the answer is the best route of any order up to
# max_order (docs/howto/search.md). R slots of P candidates, Hansen's default CMA-ES at each level.
strategy: refine
population_size: 16       # lambda per slot, at every level but a last of its own (8 x 16: more
                          # corridors tried than 4 x 32)
restarts: 8               # slots side by side
generations: null         # stop rule: generations, evaluations, seconds or stall; the levels
max_evaluations: 124800   # share the budget (first_share to the first level, the rest evenly)
max_seconds: null         # a time budget: the levels' shares are re-planned from the speed measured
stall_generations: null
stall_tolerance: 1.0e-4
seed: 0
checkpoint_every: 25
seed_straight_line: false # the straight line is infeasible; the first level starts from random means
max_order: 12             # the finest level (the order of every reported route)
order_step: 3             # levels: parameterization.order, + order_step, ..., max_order
first_share: 0.4          # of the budget, to the first level (finding the corridors)
last_share: null          # of the budget, to the last level (null: as a middle level's;
                          # conf/search/<operation>_refine.yaml sets each operation's)
sigma0: 0.25              # the first level's initial step, normalised units
sigma_refine: 0.05        # a later level's largest initial step (and its restarts', around the best) ...
sigma_ratio: 1.0          # ... down to sigma_refine / sigma_ratio: slot r of R starts with
                          # sigma_refine / sigma_ratio^(r / (R - 1)) (1: all the same; 10 measured worse)
share_routes: null        # null: slots share routes in a one-objective run, not in a front's slots
keep_within: 0.02         # at a level's end, slots within 2 % of the best refine their own route
feasibility_margin: null  # the search's routes keep every limit with this to spare (float32; null: 0)
give_up: null             # at a later level, a run not within keep_within of its slot's best after
                          # this many restart windows (10 + 30 D / lambda) restarts around it (null: never)
inherit_shape: null       # a later level's runs (its start, elevated, and its restarts) begin with this
                          # weight of the shape their run before learned, against the identity
                          # (a departure's: 0.8, conf/search/departure_refine.yaml; null: none)
corridor_seeds: 0         # first-level slots that begin on the emptiest corridor (search/tracks.py; measured not to pay)
corridor_sigma: 0.1       # their initial step
coarse_nodes: null        # nodes K of every level but the last, where fewer than parameterization.nodes
                          # (arrivals and departures: 51, from conf/search/<operation>_refine.yaml);
                          # (null, or as many or more: every level on parameterization.nodes)
last_nodes: null          # with coarse levels, the nodes of the last level's search where fewer than
                          # parameterization.nodes (arrivals: 101, from conf/search/arrival_refine.yaml);
                          # the limits and every reported number stay on parameterization.nodes
last_restarts: null       # the last level's slots (null: restarts), each refining one of the best
last_population_size: null  # routes, and their lambda at most (null: population_size): the
                          # largest with last_restarts x lambda dividing restarts x population_size;
                          # a generation (R x P evaluations) is then R x P / (last_restarts x
                          # lambda) CMA-ES iterations of the last level
mean_low: 0.2
mean_high: 0.8
tol_fun: null
tol_x: null
eval_chunk: 2
observer_tile: 2048
polish:
  enabled: false
  steps: 200
  learning_rate: 0.003
  penalty: 1000.0
