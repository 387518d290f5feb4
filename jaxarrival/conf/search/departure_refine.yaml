# @package optimizer
# A departure's multilevel search (operation=departure with optimizer=refine, the default): every
# level but the last scored on 51 nodes, the limits and the last level on parameterization.nodes,
# every reported number in float64 on those (docs/howto/search.md, "Coarse levels on fewer
# nodes"). Measured on the nine cases of docs/departures.md (section 7, "How long it takes"): the
# same quality as every level on 201 nodes in less than half the time. optimizer.coarse_nodes=null
# optimizer.last_share=null: every level on parameterization.nodes; a front run (objectives lists
# two or three) scores every level on those by itself, and says so. Arrivals: arrival_refine.yaml.
coarse_nodes: 51          # 0.08-0.16 % low on the paper optima against 201; rank correlation 0.9996
last_share: 0.15          # of the budget, to the last level (on parameterization.nodes, 4 x slower);
                          # the middle level has what first_share leaves
