"""Census rasters in projected map coordinates (ESRI ASCII in numpy, GeoTIFF through rasterio),
turned into the runway frame by the threshold position and the runway heading."""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from typing import Any

import numpy as np

from jaxarrival.errors import InputError
from jaxarrival.geo.frame import crs_string
from jaxarrival.parsing import parses_as_float
from jaxarrival.populations.base import (
    ASC_KEYS,
    RUNWAY_HELP,
    TIFF_MAGIC,
    Population,
    finite_number,
    read_head,
    read_text,
)
from jaxarrival.populations.registry import (
    RUNWAY_KEYS,
    PopulationRequest,
    register_reader,
    require_path,
)

_NOT_KEYS = frozenset({"nan", "inf", "infinity"})  # words a row of cells may start with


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
    """Map coordinates (easting, northing) -> the runway frame of MODEL.md section 1.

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


def _raster_population(
    values: np.ndarray,
    nodata: np.ndarray,
    affine: tuple[float, float, float, float, float, float],
    frame: Mapping[str, float] | None,
    name: str,
    to_frame=None,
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
    """
    a, b, c, d, e, f = affine
    rows, cols = values.shape
    keep = ~nodata & (values > 0.0)
    if not keep.any():
        raise InputError(
            f"{name}: no residents in any cell (every cell is 0 or NODATA); "
            "the cost would be zero for every trajectory"
        )
    row, col = np.nonzero(keep)  # row-major, first row first
    centre_col, centre_row = col + 0.5, row + 0.5
    if to_frame is None:
        def to_frame(east, north):
            return runway_frame(east, north, **frame)

        corner_col = np.array([0.0, cols, 0.0, cols])
        corner_row = np.array([0.0, 0.0, rows, rows])
    else:  # the outline, 4 samples a cell along each edge
        along_c = np.linspace(0.0, cols, 4 * cols + 1)
        along_r = np.linspace(0.0, rows, 4 * rows + 1)
        corner_col = np.concatenate([along_c, along_c, np.zeros_like(along_r), np.full_like(along_r, cols)])
        corner_row = np.concatenate([np.zeros_like(along_c), np.full_like(along_c, rows), along_r, along_r])
    x_m, y_m = to_frame(c + a * centre_col + b * centre_row, f + d * centre_col + e * centre_row)
    corner_x, corner_y = to_frame(c + a * corner_col + b * corner_row, f + d * corner_col + e * corner_row)
    bad = ~(np.isfinite(x_m) & np.isfinite(y_m))
    if bad.any():
        i = int(np.argmax(bad))
        raise InputError(f"{name}: the cell in row {int(row[i]) + 1}, column {int(col[i]) + 1} cannot be "
                         "placed in the runway frame (outside the coordinate system's area of use?)")
    ok = np.isfinite(corner_x) & np.isfinite(corner_y)
    corner_x, corner_y = corner_x[ok], corner_y[ok]
    residents = values[keep]
    return Population(
        x_m=x_m,
        y_m=y_m,
        residents=residents,
        extent_m=(
            float(corner_x.min()), float(corner_x.max()), float(corner_y.min()), float(corner_y.max())
        ),
        name=name,
        grid_shape=None,
    )


def _runway_settings(threshold_x_m: Any, threshold_y_m: Any, runway_heading_deg: Any) -> dict[str, float]:
    """The three runway settings as finite floats (checked before any file is read)."""
    return {
        key: finite_number(value, f"population.{key}")
        for key, value in zip(RUNWAY_KEYS, (threshold_x_m, threshold_y_m, runway_heading_deg))
    }


def read_ascii_grid(
    path: str | os.PathLike,
    *,
    threshold_x_m: float,
    threshold_y_m: float,
    runway_heading_deg: float,
    name: str | None = None,
) -> Population:
    """Observers from a population raster in ESRI ASCII grid format (``.asc``), pure numpy.

    The header is one ``key value`` line per key, keys in any order and any letter case:
    ``ncols``, ``nrows`` (whole numbers >= 1); ``xllcorner`` or ``xllcenter`` and ``yllcorner``
    or ``yllcenter`` (the lower-left cell's outer corner or its centre, metres); ``cellsize``,
    or ``dx`` and ``dy`` for rectangular cells (metres, > 0); optionally ``NODATA_value``
    (``nan`` allowed). Then ``nrows`` lines of ``ncols`` numbers each, the first line the
    northernmost row, the first number of a line the westernmost cell; blank lines are skipped.
    Each value is the number of residents in the cell (a count, not a density: multiply a
    density by the cell area first). Coordinates must be a projected system in metres (the
    ``.prj`` beside the file is not read).

    Every cell with residents becomes one observer at its centre, turned into the runway frame by
    :func:`runway_frame`; NODATA and zero cells are dropped. Evaluation cost grows with the number
    of observers, so aggregate a fine census grid (100 m) to the resolution the noise needs first.

    Args:
        path: the ``.asc`` file (UTF-8 or ASCII text); a relative path is taken from the working
            directory.
        threshold_x_m: easting of the runway threshold in the raster's coordinates, metres.
        threshold_y_m: northing of the runway threshold, metres.
        runway_heading_deg: grid heading of the landing direction, degrees clockwise from grid
            north (see :func:`runway_frame`).
        name: ``Population.name``; defaults to ``path`` as given.

    Returns:
        Population with one observer per cell with residents > 0, in row-major order (first row
        northernmost); ``extent_m`` the bounding box, in the runway frame, of the whole raster's
        four outer corners (NODATA and empty cells included, as a map's extent includes its
        empty cells); ``grid_shape`` None, since the observers are not a full row-major grid of
        the runway frame. With a heading that is not a multiple of 90 deg that box is larger
        than the raster, so :func:`coverage_shortfall` can miss a search-box corner the raster
        does not reach.

    Raises:
        InputError: a threshold or heading that is not finite; missing or unreadable file;
            unknown, duplicate, missing or conflicting header key; a non-numeric, non-finite or
            out-of-range header value (``cellsize <= 0``, ``nrows < 1``); the wrong number of
            rows or of values in a row; a cell that is not a number, NaN (unless NODATA is NaN),
            infinite, or negative and not NODATA; no residents in any cell. The message names
            the file, and the line (and column) where there is one.
    """
    frame = _runway_settings(threshold_x_m, threshold_y_m, runway_heading_deg)
    shown = os.fspath(path) if name is None else name
    values, nodata, affine = parse_ascii_grid(path, shown)
    return _raster_population(values, nodata, affine, frame, shown)


def parse_ascii_grid(path: str | os.PathLike, shown: str):
    """The cells of an ESRI ASCII grid (format and errors as :func:`read_ascii_grid`).

    Returns:
        (values (rows, cols) float64, nodata (rows, cols) bool, affine (a, b, c, d, e, f) in
        rasterio's order).
    """
    text = read_text(path, "population raster")

    header: dict[str, tuple[str, str, int]] = {}  # lower-case key -> (key as written, value, line)
    rows: list[tuple[int, list[str]]] = []  # (line number, values) per row of cells
    for number, line in enumerate(text.splitlines(), start=1):
        fields = line.split()
        if not fields:
            continue
        word = fields[0]
        if not rows and word[0].isalpha() and word.lower() not in _NOT_KEYS:
            key = word.lower()
            if key not in ASC_KEYS:
                raise InputError(
                    f"{shown} line {number}: unknown header key {word!r} "
                    "(known: ncols, nrows, xllcorner|xllcenter, yllcorner|yllcenter, cellsize|dx+dy, "
                    "NODATA_value)"
                )
            if len(fields) != 2:
                raise InputError(f"{shown} line {number}: header line {line.strip()!r} must be 'key value'")
            if key in header:
                raise InputError(
                    f"{shown} line {number}: duplicate header key {word!r} (already on line {header[key][2]})"
                )
            header[key] = (word, fields[1], number)
            continue
        rows.append((number, fields))

    def given(key: str) -> bool:
        return key in header

    def whole(key: str) -> int:
        if not given(key):
            raise InputError(f"{shown}: missing header key {key!r}")
        word, value, number = header[key]
        try:
            result = int(value)
        except ValueError:
            raise InputError(f"{shown} line {number}: {word} {value!r} is not a whole number") from None
        if result < 1:
            raise InputError(f"{shown} line {number}: {word} must be at least 1, got {value!r}")
        return result

    def real(key: str, *, positive: bool = False, nan_ok: bool = False) -> float:
        word, value, number = header[key]
        try:
            result = float(value)
        except ValueError:
            raise InputError(f"{shown} line {number}: {word} {value!r} is not a number") from None
        if not (math.isfinite(result) or (nan_ok and math.isnan(result))):
            raise InputError(f"{shown} line {number}: {word} {value!r} is not finite")
        if positive and not result > 0.0:
            raise InputError(f"{shown} line {number}: {word} must be positive, got {value!r}")
        return result

    def one_of(corner: str, centre: str) -> str:
        if given(corner) and given(centre):
            raise InputError(
                f"{shown} line {header[centre][2]}: both {header[corner][0]} (line {header[corner][2]}) "
                f"and {header[centre][0]} given; keep one"
            )
        if not (given(corner) or given(centre)):
            raise InputError(f"{shown}: missing header key {corner!r} (or {centre!r})")
        return corner if given(corner) else centre

    n_cols, n_rows = whole("ncols"), whole("nrows")
    x_key, y_key = one_of("xllcorner", "xllcenter"), one_of("yllcorner", "yllcenter")
    if given("cellsize"):
        for key in ("dx", "dy"):
            if given(key):
                raise InputError(
                    f"{shown} line {header[key][2]}: both {header['cellsize'][0]} "
                    f"(line {header['cellsize'][2]}) and {header[key][0]} given; keep one"
                )
        dx = dy = real("cellsize", positive=True)
    else:
        if not (given("dx") or given("dy")):
            raise InputError(f"{shown}: missing header key 'cellsize' (or 'dx' and 'dy')")
        for key in ("dx", "dy"):
            if not given(key):
                raise InputError(f"{shown}: missing header key {key!r} (dx and dy go together)")
        dx, dy = real("dx", positive=True), real("dy", positive=True)
    x_west = real(x_key) - (0.5 * dx if x_key == "xllcenter" else 0.0)
    y_south = real(y_key) - (0.5 * dy if y_key == "yllcenter" else 0.0)
    nodata_value = real("nodata_value", nan_ok=True) if given("nodata_value") else None

    if len(rows) > n_rows:
        raise InputError(f"{shown} line {rows[n_rows][0]}: row {n_rows + 1} of cells, but nrows is {n_rows}")
    if len(rows) < n_rows:
        raise InputError(f"{shown}: only {len(rows)} rows of cells, but nrows is {n_rows}")
    values = np.empty((n_rows, n_cols), dtype=np.float64)
    for i, (number, fields) in enumerate(rows):
        if len(fields) != n_cols:
            raise InputError(f"{shown} line {number}: {len(fields)} values, but ncols is {n_cols}")
        try:
            values[i] = np.asarray(fields, dtype=np.float64)
        except ValueError:
            j = next(j for j, field in enumerate(fields) if not parses_as_float(field))
            raise InputError(
                f"{shown} line {number}, column {j + 1}: {fields[j]!r} is not a number"
            ) from None

    def first(mask: np.ndarray) -> tuple[str, str]:
        i, j = (int(k) for k in np.argwhere(mask)[0])
        return f"{shown} line {rows[i][0]}, column {j + 1}", rows[i][1][j]

    nan_is_nodata = nodata_value is not None and math.isnan(nodata_value)
    if nan_is_nodata:
        nodata = np.isnan(values)
    elif nodata_value is not None:
        nodata = values == nodata_value
    else:
        nodata = np.zeros(values.shape, dtype=bool)
    if np.isnan(values).any() and not nan_is_nodata:
        where, field = first(np.isnan(values))
        raise InputError(f"{where}: {field!r} is NaN (mark cells without data with NODATA_value)")
    if np.isinf(values).any():
        where, field = first(np.isinf(values))
        raise InputError(f"{where}: {field!r} is not finite")
    negative = (values < 0.0) & ~nodata
    if negative.any():
        where, field = first(negative)
        marker = (
            f"NODATA_value is {header['nodata_value'][1]}" if given("nodata_value") else "no NODATA_value"
        )
        raise InputError(f"{where}: residents {field!r} is negative ({marker})")
    affine = (dx, 0.0, x_west, 0.0, -dy, y_south + n_rows * dy)
    return values, nodata, affine




def read_geotiff(
    path: str | os.PathLike,
    *,
    threshold_x_m: float,
    threshold_y_m: float,
    runway_heading_deg: float,
    band: int = 1,
    name: str | None = None,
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

    Returns:
        Population as from :func:`read_ascii_grid` (cells in row-major order of the file).

    Raises:
        InputError: a threshold or heading that is not finite; missing file; rasterio not
            installed; a file rasterio cannot read; no such band; a coordinate system not in
            metres; a cell that is NaN (unless nodata is NaN), infinite or negative and not
            nodata; no residents in any cell.
    """
    frame = _runway_settings(threshold_x_m, threshold_y_m, runway_heading_deg)
    shown = os.fspath(path) if name is None else name
    values, nodata, affine, crs = open_geotiff(path, shown, band)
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
    return _raster_population(values, nodata, affine, frame, shown)


def open_geotiff(path: str | os.PathLike, shown: str, band: int = 1):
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


def read_raster(
    path: str | os.PathLike,
    *,
    threshold_x_m: float,
    threshold_y_m: float,
    runway_heading_deg: float,
    name: str | None = None,
) -> Population:
    """Observers from a population raster: a GeoTIFF or an ESRI ASCII grid, told by content.

    A file that starts with a TIFF signature (``II*\\0``, ``MM\\0*`` or BigTIFF's) goes to
    :func:`read_geotiff`, any other to :func:`read_ascii_grid`; the file name does not matter.

    Args:
        path, threshold_x_m, threshold_y_m, runway_heading_deg, name: as in
            :func:`read_ascii_grid`.

    Returns:
        Population as from the reader.

    Raises:
        InputError: as the reader.
    """
    frame = _runway_settings(threshold_x_m, threshold_y_m, runway_heading_deg)
    reader = read_geotiff if read_head(path, "population raster") in TIFF_MAGIC else read_ascii_grid
    return reader(path, **frame, name=name)


def read_raster_in_frame(
    path: str | os.PathLike,
    frame,
    *,
    crs: Any = None,
    band: int = 1,
    name: str | None = None,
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
        values, nodata, affine, file_crs = open_geotiff(path, shown, band)
    else:
        values, nodata, affine = parse_ascii_grid(path, shown)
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
    return _raster_population(values, nodata, affine, None, shown,
                              to_frame=lambda e, n: frame.from_crs(src, e, n, setting="population.crs"))


def _read_config(req: PopulationRequest) -> Population:
    """``kind: raster``: the raster at ``path``, placed by the threshold settings or, in a runway
    scenario without them, reprojected with its coordinate system."""
    path = require_path(req)
    if not req.runway and req.frame is not None:
        return read_raster_in_frame(path, req.frame, crs=req.crs)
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
    return read_raster(path, **req.runway)


register_reader("raster", _read_config, ("path", "crs", *RUNWAY_KEYS))
