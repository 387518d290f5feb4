# Bernstein state parameterization (docs/model.md sections 2 and 7).
order: 6        # polynomial order n: n+1 control points per coordinate, 3(n-1) free
nodes: 201      # K nodes uniform in tau, K-1 straight noise segments
# Search box of the free control points; the optimiser sees P = lo + (hi - lo) p with p in [0, 1].
box:
  x_min_m: -75000.0
  x_max_m: 0.0
  y_min_m: -25000.0
  y_max_m: 25000.0
  h_min_m: 0.0
  h_max_m: 3500.0
