# @package optimizer
# An arrival's multilevel search (optimizer=refine, the default): the first two levels (orders 6
# and 9, 8 slots of 16) scored on 51 nodes, the last (order 12, one slot of 32 refining the best
# route) on 101 with 60 % of a budget of 166 400 evaluations; the limits and every reported
# number on parameterization.nodes, in float64 (docs/howto/search.md, "Coarse levels on fewer
# nodes" and "The last level: one slot, four times the steps"). Measured over 20 seeds of each
# paper map (docs/results.md, "The last level of one slot"). Earlier defaults:
# optimizer.last_restarts=null optimizer.last_population_size=null gives the one before (the last
# level of 8 slots of 16, docs/results.md, "The last level on 101 nodes"); with
# optimizer.last_nodes=null optimizer.max_evaluations=124800 optimizer.first_share=0.4
# optimizer.last_share=0.45 as well, the one of the morning of 2026-12-24 (the last level on
# parameterization.nodes). A front run (objectives lists two or three) scores every level on
# parameterization.nodes, with all its slots, by itself, and says so.
coarse_nodes: 51          # 0.08-0.16 % low on the paper optima against 201; rank correlation 0.9996
last_nodes: 101           # the last level's noise on 100 segments, half the cost of 200; the
                          # answers 0.03-0.10 % low against 201 on the paper cases
max_evaluations: 166400   # 1 300 generations of 8 x 16; 13.3 million noise segments, less time than
                          # the 14.9 million of 124 800 with the last level on 201 nodes
first_share: 0.3          # of the budget, to the first level (390 generations, finding the corridors)
last_share: 0.6           # to the last level (780 generations); the middle level has 0.1
last_restarts: 1          # the last level refines the best route in one slot ...
last_population_size: 32  # ... of 32: 4 CMA-ES iterations a generation, 3 120 in all where 8
                          # slots of 16 took 780 steps each from the same route
give_up: 5                # a last-level run not within 2 % of the best after 5 x 41 iterations
                          # (wandered off on a route's limits) restarts around it
feasibility_margin: 1.0e-5 # every limit with 1e-5 to spare in the float32 search: a route it
                          # finds on a limit stays feasible in float64 (one slot has no other)
