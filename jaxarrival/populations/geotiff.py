"""GeoTIFF population rasters through rasterio, an optional extra (``pip install
'jaxarrival[raster]'``): imported when a GeoTIFF is read, its absence a one-line error."""

from __future__ import annotations

import math
import os

import numpy as np

from jaxarrival.errors import InputError
from jaxarrival.limits import Limits, check_raster_cells
from jaxarrival.populations.base import Population, read_head
from jaxarrival.populations.placement import raster_population, runway_settings


def read_geotiff(
    path: str | os.PathLike,
    *,
    threshold_x_m: float,
    threshold_y_m: float,
    runway_heading_deg: float,
    band: int = 1,
    name: str | None = None,
    limits: Limits = Limits(),
) -> Population:
    """Observers from a population raster in GeoTIFF format, through rasterio (optional extra).

    Needs ``pip install 'jaxarrival[raster]'`` (rasterio, imported here only). The band holds
    residents per cell (a count, not a density); the geotransform places the cells (a rotated
    or sheared geotransform is followed too); the band's nodata value, if any, marks cells
    without data. A coordinate system in degrees or in units other than metres is refused; a
    file without one is taken to be in metres. Cells become observers exactly as in
    :func:`read_ascii_grid`.

    Args:
        path: the GeoTIFF; a relative path is taken from the working directory.
        threshold_x_m, threshold_y_m, runway_heading_deg: as in :func:`read_ascii_grid`.
        band: which band holds the residents, from 1.
        name: ``Population.name``; defaults to ``path`` as given.
        limits: a raster of more than ``limits.max_raster_cells`` cells is refused from its
            header, before the band is read.

    Returns:
        Population as from :func:`read_ascii_grid` (cells in row-major order of the file).

    Raises:
        InputError: a threshold or heading that is not finite; missing file; rasterio not
            installed; a file rasterio cannot read; no such band; a coordinate system not in
            metres; a cell that is NaN (unless nodata is NaN), infinite or negative and not
            nodata; no residents in any cell.
    """
    frame = runway_settings(threshold_x_m, threshold_y_m, runway_heading_deg)
    shown = os.fspath(path) if name is None else name
    values, nodata, affine, crs = open_geotiff(path, shown, band, limits)
    if crs is not None:
        import rasterio.errors  # optional extra: rasterio (pip install 'jaxarrival[raster]')

        if crs.is_geographic:
            raise InputError(
                f"{shown}: coordinates are in degrees ({crs.to_string()}); use a runway scenario "
                "(scenario=runway: the raster is reprojected with its coordinate system) or reproject "
                "the raster to a projected coordinate system in metres (e.g. the local UTM zone)"
            )
        try:
            unit, factor = crs.linear_units_factor
        except rasterio.errors.CRSError:
            unit, factor = "unknown units", None
        if factor is None or abs(float(factor) - 1.0) > 1e-12:
            raise InputError(
                f"{shown}: coordinates are in {unit} ({crs.to_string()}), not metres; reproject the raster"
            )
    return raster_population(values, nodata, affine, frame, shown, limits=limits)


def open_geotiff(path: str | os.PathLike, shown: str, band: int = 1, limits: Limits = Limits()):
    """The cells of a GeoTIFF band and its coordinate system (errors as :func:`read_geotiff`).

    Returns:
        (values (rows, cols) float64, nodata (rows, cols) bool, affine (a, b, c, d, e, f),
        rasterio CRS or None).
    """
    read_head(path, "population raster")
    if isinstance(band, bool) or not isinstance(band, int) or band < 1:
        raise InputError(f"{shown}: band must be a whole number >= 1, got {band!r}")
    try:
        import rasterio  # optional extra: rasterio (pip install 'jaxarrival[raster]')
        import rasterio.errors
    except ImportError:
        raise InputError(
            f"{shown}: reading a GeoTIFF needs rasterio, which is not installed "
            "(pip install 'jaxarrival[raster]'), or convert it: gdal_translate -of AAIGrid IN.tif OUT.asc"
        ) from None
    try:
        with rasterio.open(path) as dataset:
            if band > dataset.count:
                raise InputError(f"{shown}: band {band} asked for, but the file has {dataset.count}")
            check_raster_cells(dataset.height, dataset.width, shown, limits)  # before the band is read
            native = dataset.read(band)  # (rows, cols), the band's own dtype
            nodata_value = dataset.nodatavals[band - 1]
            affine = tuple(float(v) for v in tuple(dataset.transform)[:6])
            crs = dataset.crs
    except rasterio.errors.RasterioError as err:
        message = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise InputError(f"{shown}: not a raster rasterio can read ({message})") from None
    values = native.astype(np.float64)
    if nodata_value is None:
        nodata = np.zeros(values.shape, dtype=bool)
    elif math.isnan(nodata_value):
        nodata = np.isnan(values)
    else:  # compared in the band's dtype: a float32 nodata is not the float64 of its text
        nodata = native == np.asarray(nodata_value).astype(native.dtype)

    def first(mask: np.ndarray) -> str:
        i, j = (int(k) for k in np.argwhere(mask)[0])
        return f"{shown} band {band}, row {i + 1}, column {j + 1}: {float(values[i, j])!r}"

    if np.isnan(values).any() and not (nodata_value is not None and math.isnan(nodata_value)):
        raise InputError(f"{first(np.isnan(values))} is NaN (mark cells without data with the band's nodata)")
    if np.isinf(values).any():
        raise InputError(f"{first(np.isinf(values))} is not finite")
    negative = (values < 0.0) & ~nodata
    if negative.any():
        raise InputError(f"{first(negative)} residents are negative (nodata is {nodata_value!r})")
    return values, nodata, affine, crs
