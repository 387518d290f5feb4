"""Populations: maps, observer lists and rasters -> observers (x, y, residents), runway frame.

Three sources of observers (docs/model.md section 10), one module each:

* ``maps``: a text grid, one character per cell, first row northernmost, each symbol standing for
  a number of residents per cell; observers stand at the cell centres. The paper's three maps
  (``baseline``, ``case1``, ``case2``) ship as package data in ``jaxarrival/data/``.
* ``points``: a CSV list of observers with the header ``x_m,y_m,residents`` (any column order),
  one observer per row, any irregular layout.
* ``rasters``: a census population raster in map coordinates (a projected coordinate system in
  metres: easting, northing) with the runway threshold's position and the runway heading; each
  cell with residents becomes one observer at the cell centre, turned into the runway frame
  (:func:`runway_frame` gives the transform). ESRI ASCII grids (``.asc``) are read in pure numpy
  by :func:`read_ascii_grid`; GeoTIFF by :func:`read_geotiff` through rasterio, an optional
  extra (``pip install 'jaxarrival[raster]'``): the wheel is about 36 MB and brings packages
  nothing else here uses, while a TIFF reader of our own would have to handle compression,
  tiling and GeoKeys, exactly GDAL's job. Its absence is a one-line error. The formats are
  ``ascii_grid`` and ``geotiff``, the cells -> observers step ``placement``.

``load`` looks a ``conf/population/*.yaml`` config's kind up in ``registry``, where each reader
module registers the kinds it reads (a new reader is one module); ``coverage`` checks that
the map covers the optimiser's search box with a margin to spare, or the optimiser's best answer
is to fly round the edge of the map where nobody lives (docs/model.md section 10). A raster's extent
is the runway-frame bounding box of its outer corners; for a heading that is not a multiple of
90 deg the raster is a turned rectangle inside that box, so the check cannot see a box corner
that falls outside the raster: choose a raster that reaches well beyond the search box.

In a runway scenario (``scenario=runway``: :mod:`jaxarrival.geo`) two more sources place
themselves with pyproj: a raster in any coordinate system (``read_raster_in_frame``: GeoTIFF
with its CRS, ESRI ASCII with ``population.crs`` or a ``.prj``), and ``lonlat``, a CSV of
``lat,lon,pop`` points (WorldPop-style exports). Residents are kept cell by cell.

Everything is in the runway frame, in metres. Every bad input raises :class:`InputError` with a
one-line message that names the file (and line / column) or the setting and what is wrong.
"""

from jaxarrival.populations.base import Population
from jaxarrival.populations.coverage import (
    CoverageWarning,
    coverage_shortfall,
    warn_if_box_uncovered,
)
from jaxarrival.populations.load import load_population
from jaxarrival.populations.maps import (
    BUILTIN_MAPS,
    PAPER_MAP_GEOMETRY,
    builtin_map,
    read_map_file,
    read_map_text,
)
from jaxarrival.populations.lonlat import LONLAT_COLUMNS, read_lonlat_csv
from jaxarrival.populations.points import CSV_COLUMNS, read_csv
from jaxarrival.populations.rasters import (
    read_ascii_grid,
    read_geotiff,
    read_raster,
    read_raster_in_frame,
    runway_frame,
)

__all__ = [
    "BUILTIN_MAPS", "CSV_COLUMNS", "LONLAT_COLUMNS", "CoverageWarning", "PAPER_MAP_GEOMETRY", "Population",
    "builtin_map", "coverage_shortfall", "load_population", "read_ascii_grid", "read_csv",
    "read_geotiff", "read_lonlat_csv", "read_map_file", "read_map_text", "read_raster",
    "read_raster_in_frame", "runway_frame",
    "warn_if_box_uncovered",
]
