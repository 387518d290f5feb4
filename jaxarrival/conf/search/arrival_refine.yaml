# @package optimizer
# An arrival's multilevel search (optimizer=refine, the default): the first two levels (orders 6
# and 9) scored on 51 nodes, the last (order 12) on parameterization.nodes with 45 % of the
# budget; the limits and every reported number on parameterization.nodes, in float64
# (docs/howto/search.md, "Coarse levels on fewer nodes"). Measured over 20 seeds of each paper
# map against every level on 201 nodes (docs/results.md, "Twenty seeds"): as close to the best
# known or closer, in two thirds of the time. optimizer.coarse_nodes=null optimizer.last_share=null:
# every level on parameterization.nodes, the last with a middle level's share (before 2026-12-24);
# a front run (objectives lists two or three) scores every level on those by itself, and says so.
coarse_nodes: 51          # 0.08-0.16 % low on the paper optima against 201; rank correlation 0.9996
last_share: 0.45          # of the budget, to the last level (on parameterization.nodes, 4 x slower);
                          # the middle level has what first_share leaves (0.15)
