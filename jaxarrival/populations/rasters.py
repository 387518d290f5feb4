"""Census rasters in projected map coordinates (ESRI ASCII in numpy, GeoTIFF through rasterio),
turned into the runway frame by the threshold position and the runway heading, or reprojected into
a runway scenario's frame; the ``raster`` kind of population config.

The readers by format live beside this module (``ascii_grid``, ``geotiff``; the cells ->
observers step in ``placement``); their public names are importable from here too.
"""

from __future__ import annotations

import os
from typing import Any

from jaxarrival.errors import InputError
from jaxarrival.geo.frame import crs_string
from jaxarrival.limits import Limits
from jaxarrival.populations.ascii_grid import parse_ascii_grid, read_ascii_grid
from jaxarrival.populations.base import RUNWAY_HELP, TIFF_MAGIC, Population, read_head, read_text
from jaxarrival.populations.geotiff import open_geotiff, read_geotiff
from jaxarrival.populations.placement import raster_population, runway_frame, runway_settings
from jaxarrival.populations.registry import (
    RUNWAY_KEYS,
    PopulationRequest,
    register_reader,
    require_path,
)

__all__ = [
    "RUNWAY_KEYS", "open_geotiff", "parse_ascii_grid", "read_ascii_grid", "read_geotiff",
    "read_raster", "read_raster_in_frame", "runway_frame",
]


def read_raster(
    path: str | os.PathLike,
    *,
    threshold_x_m: float,
    threshold_y_m: float,
    runway_heading_deg: float,
    name: str | None = None,
    limits: Limits = Limits(),
) -> Population:
    """Observers from a population raster: a GeoTIFF or an ESRI ASCII grid, told by content.

    A file that starts with a TIFF signature (``II*\\0``, ``MM\\0*`` or BigTIFF's) goes to
    :func:`read_geotiff`, any other to :func:`read_ascii_grid`; the file name does not matter.

    Args:
        path, threshold_x_m, threshold_y_m, runway_heading_deg, name, limits: as in
            :func:`read_ascii_grid`.

    Returns:
        Population as from the reader.

    Raises:
        InputError: as the reader.
    """
    frame = runway_settings(threshold_x_m, threshold_y_m, runway_heading_deg)
    reader = read_geotiff if read_head(path, "population raster") in TIFF_MAGIC else read_ascii_grid
    return reader(path, **frame, name=name, limits=limits)


def read_raster_in_frame(
    path: str | os.PathLike,
    frame,
    *,
    crs: Any = None,
    band: int = 1,
    name: str | None = None,
    limits: Limits = Limits(),
) -> Population:
    """Observers from a population raster in any coordinate system, reprojected with pyproj.

    The raster (a GeoTIFF or an ESRI ASCII grid, told by content as in :func:`read_raster`) may
    be in longitude/latitude degrees (WorldPop, GHS-POP in EPSG:4326), a UTM zone, a national
    grid, anything PROJ knows. Its coordinate system is ``crs`` when given, else the GeoTIFF's
    own, else the ``.prj`` file beside the grid (``pop.asc`` -> ``pop.prj``). Each cell with
    residents becomes one observer at its centre, the centre projected into the runway frame of
    ``frame`` (:meth:`jaxarrival.geo.RunwayFrame.from_crs`); a cell's residents are kept as they
    are, so the total is exactly the raster's, and cells outside the search box are kept (the
    coverage check wants them). Rows and columns of a geographic raster are not square in
    metres; that is fine, each observer carries its own count.

    Args:
        path: the raster file; a relative path is taken from the working directory.
        frame: the :class:`jaxarrival.geo.RunwayFrame` of the scenario.
        crs: the raster's coordinate system ('EPSG:4326', 'EPSG:32631', WKT, PROJ string), or
            None to take the file's.
        band: GeoTIFF band, from 1.
        name: ``Population.name``; defaults to ``path`` as given.
        limits: the size limits, as in :func:`read_ascii_grid` and :func:`read_geotiff`.

    Returns:
        Population with one observer per cell with residents > 0, row-major (first row first);
        ``extent_m`` the runway-frame bounding box of the raster's outline (densified edges).

    Raises:
        InputError: as :func:`read_ascii_grid` / :func:`read_geotiff` for the cells; a ``crs``
            PROJ does not know; no coordinate system anywhere; a cell PROJ cannot project.
    """
    shown = os.fspath(path) if name is None else name
    src = crs_string(crs, "population.crs") if crs is not None else None
    if read_head(path, "population raster") in TIFF_MAGIC:
        values, nodata, affine, file_crs = open_geotiff(path, shown, band, limits)
    else:
        values, nodata, affine = parse_ascii_grid(path, shown, limits)
        file_crs = None
    if src is None and file_crs is not None:
        src = crs_string(file_crs, f"{shown}: its coordinate system")
    if src is None:
        prj = os.path.splitext(os.fspath(path))[0] + ".prj"
        if os.path.isfile(prj):
            src = crs_string(read_text(prj, "coordinate system (.prj)").strip(), prj)
    if src is None:
        raise InputError(f"population.crs: {shown} says nothing of its coordinate system (no GeoTIFF CRS, "
                         "no .prj beside it); set population.crs, e.g. EPSG:4326 for longitude/latitude")
    return raster_population(values, nodata, affine, None, shown,
                              to_frame=lambda e, n: frame.from_crs(src, e, n, setting="population.crs"),
                              limits=limits)


def _read_config(req: PopulationRequest) -> Population:
    """``kind: raster``: the raster at ``path``, placed by the threshold settings or, in a runway
    scenario without them, reprojected with its coordinate system."""
    path = require_path(req)
    if not req.runway and req.frame is not None:
        return read_raster_in_frame(path, req.frame, crs=req.crs, limits=req.limits)
    if req.crs is not None:
        raise InputError(f"population.crs: {req.crs!r} is set with the threshold settings; the runway "
                         "frame from a threshold in map coordinates needs no coordinate system "
                         "(for a reprojection use a runway scenario and leave threshold_* unset)")
    missing = [key for key in RUNWAY_KEYS if key not in req.runway]
    if missing:
        raise InputError(
            f"population.{missing[0]}: required for kind 'raster' ({RUNWAY_HELP[missing[0]]}), "
            "unless the scenario is a runway scenario (then the raster is reprojected)"
        )
    return read_raster(path, **req.runway, limits=req.limits)


register_reader("raster", _read_config, ("path", "crs", *RUNWAY_KEYS))
