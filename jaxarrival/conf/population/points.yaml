# Observers as WGS 84 points, for a runway scenario: a CSV with the header lat,lon,pop (any order;
# also latitude, longitude, population), one observer per row (e.g. a WorldPop export of cell
# centres). Each point is projected with pyproj into the runway frame; residents kept.
# A relative path is taken from the working directory.
kind: points
path: ???
margin_m: 5000.0
clip_box: false    # true: shrink the search box to lie inside the data, margin_m to spare
