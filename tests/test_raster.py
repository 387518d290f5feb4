"""Tests for population rasters: ESRI ASCII grids and GeoTIFFs -> observers in the runway frame.

Every raster is written here, tiny, into tmp_path. The runway frame (docs/model.md section 1: origin at
the threshold, x in the landing direction, y to the left) is checked by hand for a few headings,
against the same grid given directly as a map, against an independent complex-number rotation,
and through the evaluator and the CLI against the same observers given as a CSV.
"""

from __future__ import annotations

import json
import math
import pathlib
import subprocess
import sys
import warnings

import numpy as np
import pytest
from omegaconf import OmegaConf

from jaxarrival.errors import InputError
from jaxarrival.populations import (
    Population,
    coverage_shortfall,
    load_population,
    read_ascii_grid,
    read_csv,
    read_geotiff,
    read_map_text,
    read_raster,
    runway_frame,
)

REPO = pathlib.Path(__file__).resolve().parents[1]
CONF = REPO / "jaxarrival" / "conf" / "population"

# A 2 x 3 raster, lower-left corner (1000, 2000), 100 m cells; one NODATA and one empty cell.
SMALL = """ncols 3
NROWS 2
xllcorner 1000
yllcorner 2000
cellsize 100
NODATA_value -9999
1 0 -9999
4 5 6
"""


def write(tmp_path: pathlib.Path, text: str, name: str = "pop.asc") -> pathlib.Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def asc_text(values: np.ndarray, xll: float, yll: float, cell: float, nodata: float | None = -9999.0) -> str:
    """An ESRI ASCII grid of ``values`` (rows north first), lower-left corner (xll, yll)."""
    rows, cols = values.shape
    head = [f"ncols {cols}", f"nrows {rows}", f"xllcorner {xll!r}", f"yllcorner {yll!r}",
            f"cellsize {cell!r}"]
    if nodata is not None:
        head.append(f"NODATA_value {nodata!r}")
    return "\n".join(head + [" ".join(repr(float(v)) for v in row) for row in values]) + "\n"


def rotate_complex(east, north, east0, north0, heading_deg):
    """Runway frame by complex numbers, independent of runway_frame: x + iy = (e + in) conj(d),
    d = sin(psi) + i cos(psi) the landing direction as a complex number in (east, north)."""
    psi = math.radians(heading_deg)
    z = (np.asarray(east) - east0) + 1j * (np.asarray(north) - north0)
    w = z * np.conj(math.sin(psi) + 1j * math.cos(psi))
    return w.real, w.imag


def as_set(pop: Population) -> np.ndarray:
    """(N, 3) x, y, residents sorted by x then y (to compare observers in any order)."""
    data = np.stack([pop.x_m, pop.y_m, pop.residents], axis=1)
    return data[np.lexsort((data[:, 1], data[:, 0]))]


# --------------------------------------------------------------------------------------------
# Positions by hand


def test_heading_90_is_a_translation_by_hand(tmp_path):
    # Landing east: x = E - E_thr, y = N - N_thr. Cell centres of SMALL: E 1050, 1150, 1250;
    # N 2150 (first row), 2050. NODATA and 0 dropped; row-major order kept.
    pop = read_ascii_grid(write(tmp_path, SMALL), threshold_x_m=1000.0, threshold_y_m=2000.0,
                          runway_heading_deg=90.0)
    np.testing.assert_array_equal(pop.x_m, [50.0, 50.0, 150.0, 250.0])
    np.testing.assert_array_equal(pop.y_m, [150.0, 50.0, 50.0, 50.0])
    np.testing.assert_array_equal(pop.residents, [1.0, 4.0, 5.0, 6.0])
    assert pop.extent_m == (0.0, 300.0, 0.0, 200.0)
    assert pop.grid_shape is None and pop.name == str(tmp_path / "pop.asc")
    assert pop.x_m.dtype == pop.residents.dtype == np.float64


def test_heading_0_by_hand(tmp_path):
    # Landing north: x = N - N_thr, y = -(E - E_thr) (west is on the left).
    pop = read_ascii_grid(write(tmp_path, SMALL), threshold_x_m=1000.0, threshold_y_m=2000.0,
                          runway_heading_deg=0.0)
    np.testing.assert_array_equal(pop.x_m, [150.0, 50.0, 50.0, 50.0])
    np.testing.assert_array_equal(pop.y_m, [-50.0, -50.0, -150.0, -250.0])
    assert pop.extent_m == (0.0, 200.0, -300.0, 0.0)


def test_heading_30_by_hand(tmp_path):
    # One cell, centre 100 m east and 200 m north of the threshold, landing 30 deg east of north:
    # x = 100 sin 30 + 200 cos 30 = 50 + 100 sqrt 3, y = -100 cos 30 + 200 sin 30 = 100 - 50 sqrt 3.
    text = "ncols 1\nnrows 1\nxllcenter 600\nyllcenter 700\ncellsize 20\n7\n"
    pop = read_ascii_grid(write(tmp_path, text), threshold_x_m=500.0, threshold_y_m=500.0,
                          runway_heading_deg=30.0)
    np.testing.assert_allclose(pop.x_m, [50.0 + 100.0 * math.sqrt(3.0)], rtol=0, atol=1e-9)
    np.testing.assert_allclose(pop.y_m, [100.0 - 50.0 * math.sqrt(3.0)], rtol=0, atol=1e-9)
    assert pop.residents.tolist() == [7.0]


def test_approach_lies_at_negative_x(tmp_path):
    # Runway 25 (landing 250 deg): a town 10 km out on the approach, i.e. east-north-east of the
    # threshold, is at x = -10 km on the extended centreline, as the aircraft flies toward +x.
    psi = math.radians(250.0)
    east, north = 500000.0 + 10000.0 * math.sin(psi + math.pi), 5300000.0 + 10000.0 * math.cos(psi + math.pi)
    x, y = runway_frame(east, north, threshold_x_m=500000.0, threshold_y_m=5300000.0,
                        runway_heading_deg=250.0)
    assert x == pytest.approx(-10000.0, abs=1e-6) and y == pytest.approx(0.0, abs=1e-6)
    # ... and a point 1 km to the left of the landing direction (south-south-east here) at y = +1 km.
    left = (-math.cos(psi), math.sin(psi))
    x, y = runway_frame(500000.0 + 1000.0 * left[0], 5300000.0 + 1000.0 * left[1],
                        threshold_x_m=500000.0, threshold_y_m=5300000.0, runway_heading_deg=250.0)
    assert x == pytest.approx(0.0, abs=1e-6) and y == pytest.approx(1000.0, abs=1e-6)


@pytest.mark.parametrize("heading, turns", [
    (90.0, 0), (0.0, 1), (270.0, 2), (180.0, 3), (-90.0, 2), (450.0, 0),
])
def test_quarter_turns_match_the_grid_given_directly(tmp_path, heading, turns):
    # The same cells as a map in the runway frame (x east-ward columns, y north-ward rows) and as a
    # raster in map coordinates turned by the heading: the same observers, exactly.
    rng = np.random.default_rng(3)
    grid = rng.choice([0.0, 3000.0, 6000.0, 1234.5], size=(4, 5))  # runway frame, first row y max
    cell, x_min, y_max = 250.0, -1000.0, 600.0
    text = "\n".join("".join("o.#x"[[0.0, 3000.0, 6000.0, 1234.5].index(v)] for v in row) for row in grid)
    direct = read_map_text(text, x_min_m=x_min, y_max_m=y_max, cell_dx_m=cell, cell_dy_m=cell,
                           symbols={"o": 0.0, ".": 3000.0, "#": 6000.0, "x": 1234.5})
    # The raster: the runway-frame grid turned by the heading, placed by the inverse transform
    # E = E0 + x sin psi - y cos psi, N = N0 + x cos psi + y sin psi of the runway-frame corners.
    e0, n0 = 431000.0, 5245000.0
    psi = math.radians(heading)
    corners = [(x, y) for x in (x_min, x_min + 5 * cell) for y in (y_max - 4 * cell, y_max)]
    east = [e0 + x * math.sin(psi) - y * math.cos(psi) for x, y in corners]
    north = [n0 + x * math.cos(psi) + y * math.sin(psi) for x, y in corners]
    raster = np.rot90(grid, turns)
    path = write(tmp_path, asc_text(raster, round(min(east), 6), round(min(north), 6), cell))
    pop = read_ascii_grid(path, threshold_x_m=e0, threshold_y_m=n0, runway_heading_deg=heading)
    keep = direct.residents > 0
    expected = Population(direct.x_m[keep], direct.y_m[keep], direct.residents[keep], direct.extent_m,
                          "", None)
    np.testing.assert_allclose(as_set(pop), as_set(expected), rtol=0, atol=1e-6)
    np.testing.assert_allclose(pop.extent_m, direct.extent_m, rtol=0, atol=1e-6)


def test_any_heading_matches_an_independent_rotation(tmp_path):
    rng = np.random.default_rng(7)
    values = rng.integers(0, 50, size=(6, 9)).astype(float)
    values[2, 4] = -9999.0
    xll, yll, cell, e0, n0, heading = 612345.0, 4150000.0, 500.0, 614000.0, 4151200.0, 37.5
    pop = read_ascii_grid(write(tmp_path, asc_text(values, xll, yll, cell)), threshold_x_m=e0,
                          threshold_y_m=n0, runway_heading_deg=heading)
    rows, cols = np.nonzero(values > 0)
    x, y = rotate_complex(xll + (cols + 0.5) * cell, yll + (6 - rows - 0.5) * cell, e0, n0, heading)
    np.testing.assert_allclose(pop.x_m, x, rtol=0, atol=1e-6)
    np.testing.assert_allclose(pop.y_m, y, rtol=0, atol=1e-6)
    np.testing.assert_array_equal(pop.residents, values[values > 0])
    # extent: the bounding box of the raster's four rotated outer corners
    cx, cy = rotate_complex([xll, xll + 9 * cell, xll, xll + 9 * cell],
                            [yll, yll, yll + 6 * cell, yll + 6 * cell], e0, n0, heading)
    np.testing.assert_allclose(pop.extent_m, (cx.min(), cx.max(), cy.min(), cy.max()), rtol=0, atol=1e-6)


def test_extent_of_a_square_turned_45_deg(tmp_path):
    # A 2 km square centred on the threshold, landing north-east: its bounding box is 2 sqrt 2 km wide.
    text = "ncols 2\nnrows 2\nxllcorner -1000\nyllcorner -1000\ncellsize 1000\n1 1\n1 1\n"
    pop = read_ascii_grid(write(tmp_path, text), threshold_x_m=0.0, threshold_y_m=0.0,
                          runway_heading_deg=45.0)
    half = 1000.0 * math.sqrt(2.0)
    np.testing.assert_allclose(pop.extent_m, (-half, half, -half, half), rtol=0, atol=1e-9)
    assert coverage_shortfall(pop, {"x_min_m": -1000.0, "x_max_m": 1000.0, "y_min_m": -1.0, "y_max_m": 1.0},
                              0.0) == {}


def test_header_variants(tmp_path):
    # centre-registered origin, dx/dy, any key case, blank lines, CRLF, NaN as NODATA, header order
    text = ("NCOLS 2\r\nyllcenter 2025\r\nNRows 2\r\nXLLCENTER 1050\r\nDX 100\r\ndy 50\r\n"
            "nodata_value nan\r\n\r\n3 nan\r\n\r\n0 2.5\r\n")
    pop = read_ascii_grid(write(tmp_path, text), threshold_x_m=1000.0, threshold_y_m=2000.0,
                          runway_heading_deg=90.0)
    np.testing.assert_array_equal(pop.x_m, [50.0, 150.0])
    np.testing.assert_array_equal(pop.y_m, [75.0, 25.0])
    np.testing.assert_array_equal(pop.residents, [3.0, 2.5])
    assert pop.extent_m == (0.0, 200.0, 0.0, 100.0)


def test_nodata_only_where_it_says(tmp_path):
    # Without NODATA_value a -9999 is just a negative count: refused, not silently dropped.
    text = SMALL.replace("NODATA_value -9999\n", "")
    with pytest.raises(InputError,
                       match=r"line 6, column 3: residents '-9999' is negative \(no NODATA_value\)"):
        read_ascii_grid(write(tmp_path, text), threshold_x_m=0.0, threshold_y_m=0.0, runway_heading_deg=0.0)


# --------------------------------------------------------------------------------------------
# Errors: one line, naming the file (and line / column) or the setting, and the value


def _header(**override: str | None) -> str:
    keys = {"ncols": "3", "nrows": "2", "xllcorner": "0", "yllcorner": "0", "cellsize": "100",
            "NODATA_value": "-9999"}
    keys.update(override)
    return "".join(f"{k} {v}\n" for k, v in keys.items() if v is not None)


CELLS = "1 2 3\n4 5 6\n"
ASC_ERRORS = [
    ("", "missing header key 'ncols'"),
    (_header(ncols=None) + CELLS, "missing header key 'ncols'"),
    (_header(nrows=None) + CELLS, "missing header key 'nrows'"),
    (_header(xllcorner=None) + CELLS, "missing header key 'xllcorner' (or 'xllcenter')"),
    (_header(yllcorner=None) + CELLS, "missing header key 'yllcorner' (or 'yllcenter')"),
    (_header(cellsize=None) + CELLS, "missing header key 'cellsize' (or 'dx' and 'dy')"),
    (_header(cellsize=None, dx="100") + CELLS, "missing header key 'dy' (dx and dy go together)"),
    (_header() + "NCOLS 3\n" + CELLS, "line 7: duplicate header key 'NCOLS' (already on line 1)"),
    (_header(xllcenter="50") + CELLS, "line 7: both xllcorner (line 3) and xllcenter given; keep one"),
    (_header(dx="100") + CELLS, "line 7: both cellsize (line 5) and dx given; keep one"),
    (_header(cellsiz="100") + CELLS, "line 7: unknown header key 'cellsiz'"),
    (_header(ncols="3 4") + CELLS, "line 1: header line 'ncols 3 4' must be 'key value'"),
    (_header(ncols="three") + CELLS, "line 1: ncols 'three' is not a whole number"),
    (_header(nrows="2.5") + CELLS, "line 2: nrows '2.5' is not a whole number"),
    (_header(nrows="0"), "line 2: nrows must be at least 1, got '0'"),
    (_header(xllcorner="abc") + CELLS, "line 3: xllcorner 'abc' is not a number"),
    (_header(yllcorner="inf") + CELLS, "line 4: yllcorner 'inf' is not finite"),
    (_header(cellsize="0") + CELLS, "line 5: cellsize must be positive, got '0'"),
    (_header(cellsize="-100") + CELLS, "line 5: cellsize must be positive, got '-100'"),
    (_header(cellsize=None, dx="100", dy="-5") + CELLS, "line 7: dy must be positive, got '-5'"),
    (_header(cellsize="nan") + CELLS, "line 5: cellsize 'nan' is not finite"),
    (_header(NODATA_value="none") + CELLS, "line 6: NODATA_value 'none' is not a number"),
    (_header() + "1 2 3\n", "only 1 rows of cells, but nrows is 2"),
    (_header() + CELLS + "7 8 9\n", "line 9: row 3 of cells, but nrows is 2"),
    (_header() + "1 2 3\n4 5\n", "line 8: 2 values, but ncols is 3"),
    (_header() + "1 2 3 4\n4 5 6\n", "line 7: 4 values, but ncols is 3"),
    (_header() + "1 x 3\n4 5 6\n", "line 7, column 2: 'x' is not a number"),
    (_header() + "1 2 3\n4 5,5 6\n", "line 8, column 2: '5,5' is not a number"),
    (_header() + "1 2 3\n4 5 NaN\n",
     "line 8, column 3: 'NaN' is NaN (mark cells without data with NODATA_value)"),
    (_header() + "nan 2 3\n4 5 6\n", "line 7, column 1: 'nan' is NaN"),
    (_header() + "1 2 3\n4 -inf 6\n", "line 8, column 2: '-inf' is not finite"),
    (_header() + "1 -2 3\n4 5 6\n", "line 7, column 2: residents '-2' is negative (NODATA_value is -9999)"),
    (_header() + "0 0 -9999\n-9999 0 0\n", "no residents in any cell (every cell is 0 or NODATA)"),
]


@pytest.mark.parametrize("text, part", ASC_ERRORS)
def test_ascii_grid_errors(tmp_path, text, part):
    path = write(tmp_path, text)
    with pytest.raises(InputError) as info:
        read_ascii_grid(path, threshold_x_m=0.0, threshold_y_m=0.0, runway_heading_deg=90.0)
    message = str(info.value)
    assert part in message and message.startswith(str(path)) and "\n" not in message, message


def test_missing_file_and_directory(tmp_path):
    for reader in (read_ascii_grid, read_raster, read_geotiff):
        with pytest.raises(InputError,
                           match=r"population raster file '.*none\.asc' not found \(looked for /"):
            reader(tmp_path / "none.asc", threshold_x_m=0.0, threshold_y_m=0.0, runway_heading_deg=0.0)
        with pytest.raises(InputError, match="is a directory, not a file"):
            reader(tmp_path, threshold_x_m=0.0, threshold_y_m=0.0, runway_heading_deg=0.0)


@pytest.mark.parametrize("setting, value", [
    ("runway_heading_deg", float("nan")), ("runway_heading_deg", float("inf")),
    ("runway_heading_deg", "east"), ("runway_heading_deg", None), ("threshold_x_m", float("nan")),
    ("threshold_y_m", "-inf"),
])
def test_runway_settings_must_be_finite(tmp_path, setting, value):
    settings = {"threshold_x_m": 0.0, "threshold_y_m": 0.0, "runway_heading_deg": 90.0, setting: value}
    path = write(tmp_path, SMALL)
    for reader in (read_ascii_grid, read_raster):
        with pytest.raises(InputError) as info:
            reader(path, **settings)
        assert str(info.value) == f"population.{setting}: expected a finite number, got {value!r}"
    with pytest.raises(InputError, match=f"population.{setting}: expected a finite number"):
        runway_frame(0.0, 0.0, **settings)


# --------------------------------------------------------------------------------------------
# GeoTIFF (rasterio, the optional extra) and the choice of reader


def test_geotiff_needs_rasterio_one_line(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "rasterio", None)  # import rasterio -> ImportError
    path = write(tmp_path, "II*\x00 not really a tiff", "pop.tif")
    with pytest.raises(InputError) as info:
        read_raster(path, threshold_x_m=0.0, threshold_y_m=0.0, runway_heading_deg=0.0)
    assert str(info.value) == (
        f"{path}: reading a GeoTIFF needs rasterio, which is not installed "
        "(pip install 'jaxarrival[raster]'), or convert it: gdal_translate -of AAIGrid IN.tif OUT.asc"
    )


def test_the_reader_is_chosen_by_content_not_name(tmp_path):
    # An ASCII grid named .tif is still read as one; a GeoTIFF signature goes to read_geotiff.
    pop = read_raster(write(tmp_path, SMALL, "grid.tif"), threshold_x_m=1000.0, threshold_y_m=2000.0,
                      runway_heading_deg=90.0)
    assert pop.residents.tolist() == [1.0, 4.0, 5.0, 6.0]


def _write_geotiff(path, values, transform, crs="EPSG:32633", nodata=-9999.0, dtype="float32"):
    rasterio = pytest.importorskip("rasterio")
    with rasterio.open(path, "w", driver="GTiff", height=values.shape[0], width=values.shape[1], count=1,
                       dtype=dtype, crs=crs, transform=transform, nodata=nodata) as dst:
        dst.write(values.astype(dtype), 1)
    return path


def test_geotiff_matches_the_ascii_grid(tmp_path):
    pytest.importorskip("rasterio")
    from affine import Affine

    values = np.array([[1.0, 0.0, -9999.0], [4.0, 5.0, 6.5]])
    tif = _write_geotiff(tmp_path / "pop.data", values, Affine(100.0, 0.0, 1000.0, 0.0, -100.0, 2200.0))
    kw = dict(threshold_x_m=1100.0, threshold_y_m=2050.0, runway_heading_deg=123.0)
    from_tif = read_raster(tif, **kw)  # no .tif suffix: chosen by the signature
    from_asc = read_ascii_grid(write(tmp_path, SMALL.replace("4 5 6", "4 5 6.5")), **kw)
    np.testing.assert_array_equal(from_tif.x_m, from_asc.x_m)
    np.testing.assert_array_equal(from_tif.y_m, from_asc.y_m)
    np.testing.assert_array_equal(from_tif.residents, from_asc.residents)
    assert from_tif.extent_m == from_asc.extent_m and from_tif.grid_shape is None
    assert from_tif.name == str(tif)


def test_geotiff_errors(tmp_path):
    pytest.importorskip("rasterio")
    from affine import Affine

    kw = dict(threshold_x_m=0.0, threshold_y_m=0.0, runway_heading_deg=0.0)
    good = Affine(100.0, 0.0, 0.0, 0.0, -100.0, 200.0)
    cases = [
        (dict(crs="EPSG:4326", transform=Affine(0.01, 0, 10, 0, -0.01, 50)),
         "coordinates are in degrees (EPSG:4326)"),
        (dict(crs="EPSG:2229"), "coordinates are in US survey foot (EPSG:2229), not metres"),
        (dict(values=np.array([[1.0, -3.0]])),
         "band 1, row 1, column 2: -3.0 residents are negative (nodata is -9999.0)"),
        (dict(values=np.array([[1.0, np.nan]])), "band 1, row 1, column 2: nan is NaN"),
        (dict(values=np.array([[np.inf, 1.0]])), "band 1, row 1, column 1: inf is not finite"),
        (dict(values=np.array([[0.0, -9999.0]])), "no residents in any cell"),
    ]
    for i, (case, part) in enumerate(cases):
        values = case.pop("values", np.array([[1.0, 2.0]]))
        path = _write_geotiff(tmp_path / f"bad{i}.tif", values, case.pop("transform", good), **case)
        with pytest.raises(InputError) as info:
            read_raster(path, **kw)
        assert part in str(info.value) and str(info.value).startswith(str(path)), str(info.value)
    path = _write_geotiff(tmp_path / "nan.tif", np.array([[np.nan, 2.0]]), good, nodata=float("nan"))
    assert read_geotiff(path, **kw).residents.tolist() == [2.0]  # NaN is NODATA here
    with pytest.raises(InputError, match=r"band 2 asked for, but the file has 1"):
        read_geotiff(path, **kw, band=2)
    broken = write(tmp_path, "II*\x00 not really a tiff", "broken.tif")
    with pytest.raises(InputError, match=r"broken\.tif: not a raster rasterio can read \("):
        read_raster(broken, **kw)


# --------------------------------------------------------------------------------------------
# Configuration: conf/population/raster.yaml, load_population, the structured config


def test_raster_yaml_and_load_population(tmp_path, monkeypatch):
    write(tmp_path, SMALL)
    monkeypatch.chdir(tmp_path)  # relative paths are taken from the working directory
    cfg = OmegaConf.load(CONF / "raster.yaml")
    assert cfg.kind == "raster" and cfg.margin_m == 5000.0
    with pytest.raises(InputError, match=r"^population\.path: required for kind 'raster'"):
        load_population(cfg)
    cfg.path = "pop.asc"
    with pytest.raises(InputError,
                       match=r"^population\.threshold_x_m: required for kind 'raster' \(the threshold's easting"):
        load_population(cfg)
    cfg.threshold_x_m, cfg.threshold_y_m = 1000.0, 2000.0
    with pytest.raises(InputError, match=r"^population\.runway_heading_deg: required for kind 'raster'"):
        load_population(cfg)
    cfg.runway_heading_deg = 90.0
    pop = load_population(cfg)
    assert pop.name == "pop.asc" and pop.residents.tolist() == [1.0, 4.0, 5.0, 6.0]
    with pytest.raises(InputError,
                       match=r"^population\.runway_heading_deg: 90\.0 is set but population\.kind is 'csv'"):
        load_population({"kind": "csv", "path": "pop.csv", "runway_heading_deg": 90.0})


def test_structured_config(compose, tmp_path):
    path = write(tmp_path, SMALL)
    tc = compose("population=raster", f"population.path={path}", "population.threshold_x_m=1000",
                 "population.threshold_y_m=2000", "population.runway_heading_deg=90")
    assert tc.population.runway_heading_deg == 90.0 and tc.population.kind == "raster"
    assert load_population(tc.population).residents.sum() == 16.0
    with pytest.raises(InputError,
                       match=r"population\.heading_deg: Key 'heading_deg' not in 'PopulationCfg'"):
        compose("population=raster", f"population.path={path}", "+population.heading_deg=90")
    with pytest.raises(InputError,
                       match=r"population\.runway_heading_deg: Value 'east' of type 'str' could not be"):
        compose("population=raster", f"population.path={path}", "population.runway_heading_deg=east")
    with pytest.raises(InputError, match=r"^population\.path: required for population kind 'raster'"):
        compose("population=raster")


# --------------------------------------------------------------------------------------------
# The same observers as a raster and as a CSV: the same noise and awakenings

E0, N0, HEADING = 500000.0, 5300000.0, 250.0  # runway 25, UTM-like coordinates


@pytest.fixture(scope="module")
def raster_and_csv(tmp_path_factory):
    """A 2.5 km raster round the approach of runway 25, and the same observers as a CSV written
    from the independent complex-number rotation."""
    tmp = tmp_path_factory.mktemp("raster")
    rng = np.random.default_rng(11)
    values = rng.integers(0, 4, size=(8, 10)).astype(float) * 1500.0
    values[0, 0] = -9999.0
    xll, yll, cell = E0 - 5000.0, N0 - 15000.0, 2500.0  # reaches 25 km east of the threshold
    asc = write(tmp, asc_text(values, xll, yll, cell), "town.asc")
    rows, cols = np.nonzero(values > 0)
    x, y = rotate_complex(xll + (cols + 0.5) * cell, yll + (8 - rows - 0.5) * cell, E0, N0, HEADING)
    csv = tmp / "town.csv"
    rows_text = [f"{a!r},{b!r},{r!r}\n" for a, b, r in zip(x.tolist(), y.tolist(), values[values > 0].tolist())]
    csv.write_text("x_m,y_m,residents\n" + "".join(rows_text), encoding="utf-8")
    return tmp, asc, csv


@pytest.fixture(scope="module")
def csv_report(raster_and_csv, model_for, feasible_cp):
    from jaxarrival.evaluate import evaluate_trajectory

    _, _, csv = raster_and_csv
    return evaluate_trajectory(feasible_cp, read_csv(csv), model_for()[1], nodes=41)


def test_raster_and_csv_evaluate_the_same(raster_and_csv, csv_report, model_for, feasible_cp):
    from jaxarrival.evaluate import evaluate_trajectory

    _, asc, csv = raster_and_csv
    pop = read_raster(asc, threshold_x_m=E0, threshold_y_m=N0, runway_heading_deg=HEADING)
    np.testing.assert_allclose(pop.x_m, read_csv(csv).x_m, rtol=0, atol=1e-6)
    assert pop.x_m.min() < -15000.0 < 5000.0 < pop.x_m.max()  # the approach side is at x < 0
    rep = evaluate_trajectory(feasible_cp, pop, model_for()[1], nodes=41)
    assert csv_report.awakenings > 0.0
    np.testing.assert_allclose(rep.awakenings, csv_report.awakenings, rtol=1e-9)
    np.testing.assert_allclose(rep.sel_db, csv_report.sel_db, rtol=0, atol=1e-8)


@pytest.mark.slow
def test_cli_population_raster_relative_path(raster_and_csv, csv_report, feasible_cp):
    tmp, _, _ = raster_and_csv
    traj = tmp / "traj.json"
    traj.write_text(json.dumps({k: row.tolist() for k, row in zip(("x_m", "y_m", "h_m"), feasible_cp)}))
    res = subprocess.run(
        [sys.executable, "-m", "jaxarrival.evaluate", f"trajectory={traj}", "population=raster",
         "population.path=town.asc", f"population.threshold_x_m={E0}", f"population.threshold_y_m={N0}",
         f"population.runway_heading_deg={HEADING}", "parameterization.nodes=41", "output=out.json"],
        cwd=tmp, capture_output=True, text=True, timeout=180)
    assert res.returncode == 0, res.stderr
    out = json.loads((tmp / "out.json").read_text())
    assert out["config"]["population"]["kind"] == "raster"
    np.testing.assert_allclose(out["awakenings"], csv_report.awakenings, rtol=1e-9)


# --------------------------------------------------------------------------------------------
# Figures: a raster population is drawn as a scatter (no grid_shape), with the runway frame's axes


def test_plots_fall_back_to_scatter(raster_and_csv, feasible_cp):
    from matplotlib.collections import PathCollection
    from matplotlib.image import AxesImage

    from jaxarrival import viz as plots

    _, asc, _ = raster_and_csv
    pop = read_raster(asc, threshold_x_m=E0, threshold_y_m=N0, runway_heading_deg=HEADING)
    s = np.linspace(0.0, 1.0, 30)
    traj = {"x_m": -57869.0 + 46528.0 * s, "y_m": 12000.0 * (1 - s), "h_m": 3048.0 - 2438.4 * s}
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no matplotlib complaints either
        figures = [plots.population_map(pop), plots.ground_track_map(traj, pop)]
    for fig in figures:
        ax = fig.axes[0]
        assert not any(isinstance(a, AxesImage) for a in ax.get_children())
        drawn = sum(len(a.get_offsets()) for a in ax.get_children() if isinstance(a, PathCollection))
        assert drawn == pop.x_m.size  # one marker per observer (per residents level on population_map)
