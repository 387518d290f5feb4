# A census population raster in any coordinate system, for a runway scenario (scenario=runway or
# scenario=ourairports): a GeoTIFF (its own CRS; pip install 'jaxarrival[raster]') or an ESRI
# ASCII grid (.asc: the CRS from population.crs or the .prj beside it). WorldPop and GHS-POP
# counts in longitude/latitude (EPSG:4326) work as they are. Each cell with residents becomes
# one observer at its centre, reprojected with pyproj into the runway frame (an azimuthal
# equidistant projection at the threshold, x along the runway course); each cell's residents
# are kept, so the total is the raster's; NODATA and zero cells are dropped.
# A relative path is taken from the working directory.
kind: raster
path: ???
crs: null         # e.g. EPSG:4326 or EPSG:32630; null: the file's own (GeoTIFF CRS or .prj)
margin_m: 5000.0  # warn when the search box comes closer than this to the raster's edge
clip_box: false    # true: shrink the search box to lie inside the data, margin_m to spare
