# @package optimizer
# A departure's multilevel search (operation=departure with optimizer=refine, the default): the
# first two levels (orders 6 and 9) scored on 51 nodes, the last (order 12) on 101 with half of a
# budget of 374 400 evaluations; the limits and every reported number on parameterization.nodes,
# in float64 (docs/howto/search.md, "Coarse levels on fewer nodes"). Measured on the cases of
# docs/departures.md (section 7, "How long it takes, and how close to the best"): 1-3.6 % fewer
# awakenings than the default before, in about three times its search time.
# optimizer.last_nodes=null optimizer.max_evaluations=124800 optimizer.first_share=0.4
# optimizer.last_share=0.15: the default until 2026-12-24 (the last level on
# parameterization.nodes); optimizer.coarse_nodes=null optimizer.last_nodes=null
# optimizer.last_share=null: every level on parameterization.nodes. A front run (objectives lists
# two or three) scores every level on parameterization.nodes by itself, and says so.
# Arrivals: arrival_refine.yaml.
coarse_nodes: 51          # 0.08-0.16 % low on the paper optima against 201; rank correlation 0.9996
last_nodes: 101           # the last level's noise on 100 segments, half the cost of 200
max_evaluations: 374400   # 2 925 generations of 8 x 16, three times the budget before: a
                          # departure gains at both later levels with more of them
first_share: 0.2          # of the budget, to the first level (585 generations; within 0.7 % of
                          # what ten times as many find)
last_share: 0.5           # to the last level (1 462 generations); the middle level has 0.3
last_restarts: 1          # the last level refines the best route in one slot of 32, 4 CMA-ES
last_population_size: 32  # iterations a generation (5 848 steps), as an arrival's
feasibility_margin: 1.0e-5 # every limit with 1e-5 to spare in the float32 search (one slot has
                          # no other route to fall back on in float64)
inherit_shape: 0.8        # a later level's start and restarts begin with 0.8 of the covariance shape
                          # their run before learned (A C A^T at a level's start), 0.2 of the
                          # identity: 525-533 awakenings on the A320-211's case 1 where the
                          # identity's ended at 540-545 (docs/departures.md)
sigma_refine: 0.025       # with it, a later level's initial step (an arrival's 0.05): 527.7-528.8
                          # on that case's seeds 0-2, lower on five of six runs (docs/departures.md)
give_up: null             # no give-up restarts: a departure's last-level run comes back slowly
                          # from a wide start, and restarting it lost 0.8-2.4 % (docs/departures.md)
