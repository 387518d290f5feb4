# A user's map text file in the format of the built-in maps: one character per cell, first row
# northernmost; set its origin (west edge, north edge) and cell size, and what each symbol holds.
kind: map
path: ???
x_min_m: -80000.0
y_max_m: 30000.0
cell_dx_m: 2500.0
cell_dy_m: 1250.0
symbols: {".": 3000.0, "#": 6000.0, "o": 0.0}
margin_m: 5000.0
clip_box: false    # true: shrink the search box to lie inside the data, margin_m to spare
