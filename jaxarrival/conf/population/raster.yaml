# A census population raster in map coordinates (a projected coordinate system in metres:
# easting, northing): an ESRI ASCII grid (.asc, always readable) or a GeoTIFF (needs
# pip install 'jaxarrival[raster]'), told apart by the file's content. Each cell's value is its
# residents (a count, not a density); every cell with residents becomes one observer at the cell
# centre, NODATA and zero cells are dropped. The runway threshold and heading turn the cells into
# the runway frame (docs/model.md section 1: origin at the threshold, x in the landing direction, y to
# the left): x = e sin(psi) + n cos(psi), y = -e cos(psi) + n sin(psi), with e, n the cell
# centre's easting and northing less the threshold's and psi the heading below.
# A relative path is taken from the working directory.
kind: raster
path: ???
threshold_x_m: ???        # the runway threshold's easting in the raster's coordinates, metres
threshold_y_m: ???        # the runway threshold's northing in the raster's coordinates, metres
runway_heading_deg: ???   # landing direction, degrees clockwise from grid north (not magnetic)
margin_m: 5000.0          # warn when the search box comes closer than this to the raster's edge
clip_box: false    # true: shrink the search box to lie inside the data, margin_m to spare
