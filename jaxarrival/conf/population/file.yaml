# A user's observers: a CSV file with header x_m,y_m,residents (runway frame, metres), one
# observer per row, any irregular layout. A relative path is taken from the working directory.
kind: csv
path: ???
margin_m: 5000.0
clip_box: false    # true: shrink the search box to lie inside the data, margin_m to spare
