"""Raster cells -> observers in the runway frame: the map-to-runway transform of a threshold and
a heading (:func:`runway_frame`) and the observers at the centres of the cells with residents."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from jaxarrival.errors import InputError
from jaxarrival.limits import Limits, check_observers
from jaxarrival.populations.base import Population, check_total, finite_number
from jaxarrival.populations.registry import RUNWAY_KEYS


def _sin_cos_deg(angle_deg: float) -> tuple[float, float]:
    """sin and cos of an angle in degrees, exact at whole multiples of 90 deg.

    Exact there so that an axis-aligned raster lands exactly on the cell centres that a map file
    of the same cells gives (``math.cos(math.radians(90))`` is 6e-17, not 0).
    """
    quarters = angle_deg / 90.0
    if quarters == round(quarters):
        return ((0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0))[int(round(quarters)) % 4]
    radians = math.radians(angle_deg)
    return math.sin(radians), math.cos(radians)


def runway_frame(
    easting_m: Any,
    northing_m: Any,
    *,
    threshold_x_m: float,
    threshold_y_m: float,
    runway_heading_deg: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Map coordinates (easting, northing) -> the runway frame of docs/model.md section 1.

    The runway frame has its origin at the threshold, x along the runway in the landing
    direction (an arriving aircraft flies from x < 0 toward x = 0) and y to the left of it.
    With psi the landing heading and e = E - threshold_x_m, n = N - threshold_y_m::

        x =  e sin(psi) + n cos(psi)
        y = -e cos(psi) + n sin(psi)

    so the landing direction (sin psi, cos psi) in (east, north) goes to +x and its left,
    (-cos psi, sin psi), to +y. Landing east (psi = 90 deg) is a pure translation, x = e, y = n;
    landing north (0 deg) gives x = n, y = -e; landing west (270 deg) x = -e, y = -n.

    psi is measured from *grid* north, the raster's +northing axis. A true heading differs from it
    by the projection's meridian convergence (in UTM up to about 3 deg at a zone's edge), and the
    magnetic heading in a runway's name by the magnetic variation as well: 1 deg off turns a point
    50 km out by 870 m.

    Args:
        easting_m: (...) easting in a projected coordinate system, metres.
        northing_m: (...) northing in the same system, metres; broadcast against ``easting_m``.
        threshold_x_m: easting of the runway threshold, metres, same coordinate system.
        threshold_y_m: northing of the runway threshold, metres.
        runway_heading_deg: the runway's grid heading in the landing direction, degrees clockwise
            from grid north; any finite value (taken modulo 360).

    Returns:
        (x_m, y_m): (...) float64 arrays in the runway frame, metres.

    Raises:
        InputError: a threshold coordinate or the heading is not a finite number.
    """
    east0 = finite_number(threshold_x_m, "population.threshold_x_m")
    north0 = finite_number(threshold_y_m, "population.threshold_y_m")
    sin_psi, cos_psi = _sin_cos_deg(finite_number(runway_heading_deg, "population.runway_heading_deg"))
    e = np.asarray(easting_m, dtype=np.float64) - east0
    n = np.asarray(northing_m, dtype=np.float64) - north0
    return e * sin_psi + n * cos_psi, -e * cos_psi + n * sin_psi


def raster_population(
    values: np.ndarray,
    nodata: np.ndarray,
    affine: tuple[float, float, float, float, float, float],
    frame: Mapping[str, float] | None,
    name: str,
    to_frame=None,
    limits: Limits = Limits(),
) -> Population:
    """Observers at the centres of the cells with residents, in the runway frame.

    Args:
        values: (rows, cols) residents per cell, float64, finite and >= 0 where not ``nodata``.
        nodata: (rows, cols) True for NODATA cells.
        affine: GDAL's geotransform in rasterio's order (a, b, c, d, e, f): the cell corner
            (col, row) lies at E = c + a col + b row, N = f + d col + e row, metres.
        frame: threshold_x_m, threshold_y_m, runway_heading_deg for :func:`runway_frame`, or
            None with ``to_frame``.
        name: ``Population.name`` and the start of messages.
        to_frame: instead of ``frame``, a map (E, N) -> runway-frame (x, y), e.g. a pyproj
            reprojection (:meth:`jaxarrival.geo.RunwayFrame.from_crs`); the extent is then the
            bounding box of the raster's outline, densified (a reprojected edge is curved).
        limits: more cells with residents than ``limits.max_observers`` are refused before
            they are placed.
    """
    a, b, c, d, e, f = affine
    rows, cols = values.shape
    keep = ~nodata & (values > 0.0)
    if not keep.any():
        raise InputError(
            f"{name}: no residents in any cell (every cell is 0 or NODATA); "
            "the cost would be zero for every trajectory"
        )
    check_observers(int(np.count_nonzero(keep)), name, limits)
    row, col = np.nonzero(keep)  # row-major, first row first
    centre_col, centre_row = col + 0.5, row + 0.5
    if to_frame is None:
        def to_frame(east, north):
            return runway_frame(east, north, **frame)

        along_c, along_r = np.array([0.0, cols]), np.array([0.0, rows])
    else:  # the outline, 4 samples a cell along each edge
        along_c = np.linspace(0.0, cols, 4 * cols + 1)
        along_r = np.linspace(0.0, rows, 4 * rows + 1)
    # the outline as one ring: top edge, right edge, bottom edge back, left edge back (closed)
    corner_col = np.concatenate([along_c, np.full_like(along_r[1:], cols), along_c[::-1][1:],
                                 np.zeros_like(along_r[1:])])
    corner_row = np.concatenate([np.zeros_like(along_c), along_r[1:], np.full_like(along_c[1:], rows),
                                 along_r[::-1][1:]])
    x_m, y_m = to_frame(c + a * centre_col + b * centre_row, f + d * centre_col + e * centre_row)
    corner_x, corner_y = to_frame(c + a * corner_col + b * corner_row, f + d * corner_col + e * corner_row)
    bad = ~(np.isfinite(x_m) & np.isfinite(y_m))
    if bad.any():
        i = int(np.argmax(bad))
        raise InputError(f"{name}: the cell in row {int(row[i]) + 1}, column {int(col[i]) + 1} cannot be "
                         "placed in the runway frame (outside the coordinate system's area of use?)")
    ok = np.isfinite(corner_x) & np.isfinite(corner_y)
    if not ok.any():
        raise InputError(f"{name}: no corner of the raster can be placed in the runway frame "
                         "(cell size or corner beyond a float's range, or outside the coordinate "
                         "system's area of use)")
    corner_x, corner_y = corner_x[ok], corner_y[ok]
    residents = values[keep]
    check_total(residents, name)
    return Population(
        x_m=x_m,
        y_m=y_m,
        residents=residents,
        extent_m=(
            float(corner_x.min()), float(corner_x.max()), float(corner_y.min()), float(corner_y.max())
        ),
        name=name,
        grid_shape=None,
        footprint_m=np.column_stack([corner_x, corner_y]) if ok.all() else None,
    )


def runway_settings(threshold_x_m: Any, threshold_y_m: Any, runway_heading_deg: Any) -> dict[str, float]:
    """The three runway settings as finite floats (checked before any file is read)."""
    return {
        key: finite_number(value, f"population.{key}")
        for key, value in zip(RUNWAY_KEYS, (threshold_x_m, threshold_y_m, runway_heading_deg))
    }
