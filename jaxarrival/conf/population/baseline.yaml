# The paper's population map, rebuilt: uniform 3 000 residents a cell apart from the 16 empty cells round the runway (paper figure 3).
# 36 columns of 2.5 km (x from -80 km to +10 km) by 48 rows of 1.25 km (y from -30 km to +30 km),
# first text row northernmost. 5 136 000 residents. Observers stand at the cell centres.
kind: builtin
name: baseline
path: null
x_min_m: -80000.0
y_max_m: 30000.0
cell_dx_m: 2500.0
cell_dy_m: 1250.0
symbols: {".": 3000.0, "#": 6000.0, "o": 0.0}
margin_m: 5000.0   # warn when the search box comes closer than this to the population's edge
clip_box: false    # true: shrink the search box to lie inside the data, margin_m to spare
