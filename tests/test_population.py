"""Tests for jaxarrival.populations: maps, CSV observers, config dispatch, search-box coverage."""

from __future__ import annotations

import pathlib
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from omegaconf import OmegaConf

from jaxarrival.errors import InputError
from jaxarrival.populations import (
    BUILTIN_MAPS,
    CoverageWarning,
    Population,
    builtin_map,
    coverage_shortfall,
    load_population,
    read_csv,
    read_map_file,
    read_map_text,
    warn_if_box_uncovered,
)

CONF = pathlib.Path(__file__).resolve().parents[1] / "jaxarrival" / "conf" / "population"
DEFAULT_BOX = {"x_min_m": -75000.0, "x_max_m": 0.0, "y_min_m": -25000.0, "y_max_m": 25000.0}
SYMBOLS = {".": 3000.0, "#": 6000.0, "o": 0.0}


def write(tmp_path: pathlib.Path, text: str, name: str = "obs.csv") -> pathlib.Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# --------------------------------------------------------------------------------------------
# Built-in maps


@pytest.mark.parametrize("name", BUILTIN_MAPS)
def test_builtin_map_totals_and_geometry(name):
    pop = builtin_map(name)
    assert isinstance(pop, Population)
    assert pop.name == name
    assert pop.grid_shape == (48, 36)
    assert pop.x_m.shape == pop.y_m.shape == pop.residents.shape == (1728,)
    assert pop.x_m.dtype == pop.y_m.dtype == pop.residents.dtype == np.float64
    assert pop.residents.sum() == 5_136_000.0
    assert set(np.unique(pop.residents)) <= {0.0, 3000.0, 6000.0}
    assert pop.extent_m == (-80000.0, 10000.0, -30000.0, 30000.0)
    # First observer: north-west cell centre; last: south-east.
    assert (pop.x_m[0], pop.y_m[0]) == (-78750.0, 29375.0)
    assert (pop.x_m[-1], pop.y_m[-1]) == (8750.0, -29375.0)
    # Row-major, first row northernmost.
    x_grid = pop.x_m.reshape(pop.grid_shape)
    y_grid = pop.y_m.reshape(pop.grid_shape)
    np.testing.assert_array_equal(x_grid, np.broadcast_to(x_grid[0], (48, 36)))
    np.testing.assert_array_equal(np.diff(x_grid[0]), 2500.0)
    np.testing.assert_array_equal(np.diff(y_grid[:, 0]), -1250.0)
    assert coverage_shortfall(pop, DEFAULT_BOX, 5000.0) == {}


def test_baseline_has_16_empty_cells_round_the_runway():
    pop = builtin_map("baseline")
    empty = pop.residents == 0.0
    assert empty.sum() == 16
    assert np.all(pop.residents[~empty] == 3000.0)
    # The runway sits at the origin; the empty cells lie close to it.
    assert np.all(np.abs(pop.x_m[empty]) < 10000.0)
    assert np.all(np.abs(pop.y_m[empty]) < 5000.0)


def test_builtin_case_maps_differ_from_baseline():
    base = builtin_map("baseline").residents
    for name in ("case1", "case2"):
        residents = builtin_map(name).residents
        assert np.any(residents == 6000.0)
        assert (residents == 0.0).sum() > 16
        assert not np.array_equal(residents, base)


def test_builtin_map_unknown_name():
    with pytest.raises(InputError) as info:
        builtin_map("foo")
    assert str(info.value) == "population.name: unknown population 'foo' (known: baseline, case1, case2)"


def test_builtin_map_custom_geometry_and_symbols():
    pop = builtin_map(
        "baseline", x_min_m=0.0, y_max_m=0.0, cell_dx_m=100.0, cell_dy_m=200.0, symbols={".": 1.0, "o": 0.0}
    )
    assert pop.residents.sum() == 1728 - 16
    assert pop.extent_m == (0.0, 3600.0, -9600.0, 0.0)
    assert (pop.x_m[0], pop.y_m[0]) == (50.0, -100.0)
    with pytest.raises(InputError, match=r"unknown symbol"):
        builtin_map("case1", symbols={".": 1.0, "o": 0.0})  # case1 uses '#'


# --------------------------------------------------------------------------------------------
# Map text


def test_read_map_text_custom_origin_and_cell_size():
    text = "ab\r\nba\r\naa\r\n\r\n\n"  # CRLF and trailing blank lines
    pop = read_map_text(
        text, x_min_m=100.0, y_max_m=50.0, cell_dx_m=10.0, cell_dy_m=20.0, symbols={"a": 1.0, "b": 2.5}, name="tiny"
    )
    assert pop.name == "tiny"
    assert pop.grid_shape == (3, 2)
    assert pop.extent_m == (100.0, 120.0, -10.0, 50.0)
    np.testing.assert_array_equal(pop.x_m, [105.0, 115.0, 105.0, 115.0, 105.0, 115.0])
    np.testing.assert_array_equal(pop.y_m, [40.0, 40.0, 20.0, 20.0, 0.0, 0.0])
    np.testing.assert_array_equal(pop.residents, [1.0, 2.5, 2.5, 1.0, 1.0, 1.0])


@given(
    grid=st.integers(1, 6).flatmap(
        lambda cols: st.lists(st.text(alphabet=".#o", min_size=cols, max_size=cols), min_size=1, max_size=6)
    ),
    x_min=st.floats(-1e5, 1e5),
    y_max=st.floats(-1e5, 1e5),
    dx=st.floats(1.0, 1e4),
    dy=st.floats(1.0, 1e4),
)
@settings(max_examples=40, deadline=None)
def test_read_map_text_invariants(grid, x_min, y_max, dx, dy):
    text = "\n".join(grid)
    expected = sum(SYMBOLS[c] for row in grid for c in row)
    kwargs = dict(x_min_m=x_min, y_max_m=y_max, cell_dx_m=dx, cell_dy_m=dy, symbols=SYMBOLS, name="h")
    if expected == 0.0:
        with pytest.raises(InputError, match="zero residents"):
            read_map_text(text, **kwargs)
        return
    pop = read_map_text(text, **kwargs)
    assert pop.grid_shape == (len(grid), len(grid[0]))
    assert pop.residents.sum() == expected
    x0, x1, y0, y1 = pop.extent_m
    assert np.all((pop.x_m > x0) & (pop.x_m < x1))
    assert np.all((pop.y_m > y0) & (pop.y_m < y1))
    np.testing.assert_allclose(x1 - x0, len(grid[0]) * dx)
    np.testing.assert_allclose(y1 - y0, len(grid) * dy)


GEOMETRY = dict(x_min_m=0.0, y_max_m=0.0, cell_dx_m=1.0, cell_dy_m=1.0, symbols=SYMBOLS, name="m.txt")


@pytest.mark.parametrize(
    ("text", "overrides", "parts"),
    [
        ("..\n.x\n", {}, ["m.txt", "row 2, column 2", "unknown symbol 'x'", "'.', '#', 'o'"]),
        ("...\n..\n...\n", {}, ["m.txt", "row 2 has 2 characters, expected 3"]),
        ("...\n\n...\n", {}, ["row 2 has 0 characters, expected 3"]),
        ("", {}, ["m.txt", "empty map"]),
        ("\n \n", {}, ["empty map"]),
        ("ooo\n", {}, ["m.txt", "zero residents"]),
        ("..\n", {"cell_dx_m": 0.0}, ["cell_dx_m", "positive", "0.0"]),
        ("..\n", {"cell_dy_m": -5.0}, ["cell_dy_m", "positive", "-5.0"]),
        ("..\n", {"cell_dx_m": float("nan")}, ["cell_dx_m", "finite"]),
        ("..\n", {"x_min_m": "west"}, ["x_min_m", "'west'"]),
        ("..\n", {"y_max_m": float("inf")}, ["y_max_m", "finite"]),
        ("..\n", {"symbols": {".": -1.0}}, ["symbols['.']", ">= 0"]),
        ("..\n", {"symbols": {".": "many"}}, ["symbols['.']", "'many'"]),
        ("..\n", {"symbols": {"..": 1.0}}, ["symbols", "single character"]),
        ("..\n", {"symbols": {}}, ["symbols", "non-empty"]),
    ],
)
def test_read_map_text_errors(text, overrides, parts):
    with pytest.raises(InputError) as info:
        read_map_text(text, **{**GEOMETRY, **overrides})
    message = str(info.value)
    assert "\n" not in message
    for part in parts:
        assert part in message


def test_read_map_file(tmp_path):
    path = write(tmp_path, "#.\n.o\n", "city.txt")
    geometry = {k: v for k, v in GEOMETRY.items() if k != "name"}
    pop = read_map_file(path, **geometry)
    assert pop.name == str(path)
    np.testing.assert_array_equal(pop.residents, [6000.0, 3000.0, 3000.0, 0.0])
    with pytest.raises(InputError) as info:
        read_map_file(tmp_path / "nope.txt", **geometry)
    assert "nope.txt" in str(info.value) and "not found" in str(info.value)
    bad = write(tmp_path, "#.\n.?\n", "bad.txt")
    with pytest.raises(InputError, match=r"bad\.txt: row 2, column 2: unknown symbol '\?'"):
        read_map_file(bad, **geometry)


# --------------------------------------------------------------------------------------------
# CSV


def test_read_csv_good_file(tmp_path):
    path = write(tmp_path, "x_m,y_m,residents\n-1000,200.5,10\n0,0,0\n3000,-4000,2.5\n")
    pop = read_csv(path)
    assert pop.name == str(path)
    assert pop.grid_shape is None
    np.testing.assert_array_equal(pop.x_m, [-1000.0, 0.0, 3000.0])
    np.testing.assert_array_equal(pop.y_m, [200.5, 0.0, -4000.0])
    np.testing.assert_array_equal(pop.residents, [10.0, 0.0, 2.5])
    assert pop.x_m.dtype == np.float64
    assert pop.extent_m == (-1000.0, 3000.0, -4000.0, 200.5)


def test_read_csv_irregular_layout_any_column_order(tmp_path):
    # Columns reordered, spaces round fields, a BOM, blank lines, scientific notation.
    text = "\ufeffresidents, x_m ,y_m\n\n5, -7.5e4, 1e3\n 1,12,-3\n\n7,-20000,24000\n\n"
    pop = read_csv(write(tmp_path, text))
    np.testing.assert_array_equal(pop.x_m, [-75000.0, 12.0, -20000.0])
    np.testing.assert_array_equal(pop.y_m, [1000.0, -3.0, 24000.0])
    np.testing.assert_array_equal(pop.residents, [5.0, 1.0, 7.0])
    assert pop.extent_m == (-75000.0, 12.0, -3.0, 24000.0)


@pytest.mark.parametrize(
    ("text", "parts"),
    [
        ("", ["empty file", "x_m,y_m,residents"]),
        ("  \n\n", ["empty file"]),
        ("x_m,y_m,x_m,residents\n1,2,3,4\n", ["line 1", "duplicate column 'x_m'"]),
        ("x_m,y_m\n1,2\n", ["line 1", "missing column 'residents'"]),
        ("x_m,y_m,residents,name\n1,2,3,a\n", ["line 1", "unknown column 'name'", "x_m, y_m, residents"]),
        ("x_m;y_m;residents\n1;2;3\n", ["unknown column 'x_m;y_m;residents'"]),
        ("x_m,y_m,residents\n1,2,3\n4,5\n", ["line 3", "expected 3 fields", "got 2"]),
        ("x_m,y_m,residents\n1,2,3,4\n", ["line 2", "expected 3 fields", "got 4"]),
        ("x_m,y_m,residents\n1,2,3\n\n1,north,3\n", ["line 4", "column y_m", "'north' is not a number"]),
        ("x_m,y_m,residents\n,2,3\n", ["line 2", "column x_m", "'' is not a number"]),
        ("x_m,y_m,residents\nnan,2,3\n", ["line 2", "column x_m", "not finite"]),
        ("x_m,y_m,residents\n1,-inf,3\n", ["line 2", "column y_m", "not finite"]),
        ("x_m,y_m,residents\n1,2,inf\n", ["line 2", "column residents", "not finite"]),
        ("x_m,y_m,residents\n1,2,3\n1,2,-0.5\n", ["line 3", "column residents", "negative"]),
        ("x_m,y_m,residents\n", ["no observers"]),
        ("x_m,y_m,residents\n1,2,0\n3,4,0\n", ["zero residents"]),
    ],
)
def test_read_csv_errors(tmp_path, text, parts):
    path = write(tmp_path, text, "bad.csv")
    with pytest.raises(InputError) as info:
        read_csv(path)
    message = str(info.value)
    assert "\n" not in message
    assert str(path) in message
    for part in parts:
        assert part in message


def test_read_csv_missing_file_and_directory(tmp_path):
    with pytest.raises(InputError) as info:
        read_csv(tmp_path / "absent.csv")
    assert "absent.csv" in str(info.value) and "not found" in str(info.value)
    with pytest.raises(InputError, match="is a directory"):
        read_csv(tmp_path)
    binary = tmp_path / "binary.csv"
    binary.write_bytes(b"x_m,y_m,residents\n\xff\xfe\n")
    with pytest.raises(InputError, match="not UTF-8"):
        read_csv(binary)


# --------------------------------------------------------------------------------------------
# Configuration dispatch


@pytest.mark.parametrize("name", BUILTIN_MAPS)
def test_load_population_builtin_yaml(name):
    cfg = OmegaConf.load(CONF / f"{name}.yaml")
    pop = load_population(cfg)
    assert pop.name == name
    assert pop.residents.sum() == 5_136_000.0
    assert cfg.margin_m == 5000.0


def test_load_population_csv_and_map_yaml(tmp_path, monkeypatch):
    write(tmp_path, "x_m,y_m,residents\n0,0,5\n10,10,5\n", "obs.csv")
    write(tmp_path, "..\n#o\n", "city.txt")
    monkeypatch.chdir(tmp_path)  # relative paths are taken from the working directory
    cfg = OmegaConf.load(CONF / "file.yaml")
    with pytest.raises(InputError, match=r"population\.path: required for kind 'csv'"):
        load_population(cfg)
    cfg.path = "obs.csv"
    pop = load_population(cfg)
    assert pop.name == "obs.csv" and pop.residents.sum() == 10.0
    cfg = OmegaConf.load(CONF / "map.yaml")
    with pytest.raises(InputError, match=r"population\.path: required for kind 'map'"):
        load_population(cfg)
    cfg.path = "city.txt"
    pop = load_population(cfg)
    assert pop.grid_shape == (2, 2)
    assert pop.extent_m == (-80000.0, -75000.0, 27500.0, 30000.0)
    np.testing.assert_array_equal(pop.residents, [3000.0, 3000.0, 6000.0, 0.0])


def test_load_population_plain_dict_and_errors(tmp_path):
    assert load_population({"kind": "builtin", "name": "case2"}).name == "case2"
    cases = [
        ({"kind": "shapefile"}, "population.kind: unknown kind 'shapefile' (known: builtin, csv, map, points, raster)"),
        ({"kind": "builtin", "name": "foo"}, "unknown population 'foo'"),
        ({"kind": "builtin", "name": None}, "population.name: required"),
        ({"kind": "builtin", "name": "baseline", "path": "x.csv"}, "population.path: 'x.csv' is set"),
        ({"kind": "builtin", "name": "baseline", "cell_dx": 1.0}, "population.cell_dx: unknown setting"),
        ({"kind": "csv", "path": str(tmp_path / "none.csv")}, "not found"),
        ({"kind": "map", "path": "m.txt", "x_min_m": 0.0}, "population.y_max_m: required for kind 'map'"),
    ]
    for cfg, part in cases:
        with pytest.raises(InputError) as info:
            load_population(cfg)
        assert part in str(info.value), (cfg, str(info.value))


def test_a_new_kind_is_one_registered_reader():
    """A toy kind registered from here alone: the loader finds it, passes it the settings it
    reads, refuses the threshold settings it does not read, and lists it among the kinds."""
    from jaxarrival.populations import registry

    def read_toy(req: registry.PopulationRequest) -> Population:
        registry.reject_runway(req)
        n = int(req.settings["toy_count"])
        return Population(x_m=np.arange(n, dtype=float), y_m=np.zeros(n), residents=np.ones(n),
                          extent_m=(0.0, float(n), 0.0, 0.0), name="toy", grid_shape=None)

    registry.register_reader("toy", read_toy, ("toy_count",))
    try:
        with pytest.raises(ValueError, match="registered already"):
            registry.register_reader("toy", read_toy, ())
        pop = load_population({"kind": "toy", "toy_count": 3})
        np.testing.assert_array_equal(pop.x_m, [0.0, 1.0, 2.0])
        with pytest.raises(InputError, match="population.threshold_x_m: 1.0 is set but population.kind is "
                                             "'toy'; only kind 'raster' uses it"):
            load_population({"kind": "toy", "toy_count": 3, "threshold_x_m": 1.0})
        with pytest.raises(InputError, match=r"known: builtin, csv, map, points, raster, toy\)"):
            load_population({"kind": "nope"})
    finally:
        del registry.READERS["toy"]
    with pytest.raises(InputError, match="population.toy_count: unknown setting"):
        load_population({"kind": "builtin", "name": "case2", "toy_count": 3})


# --------------------------------------------------------------------------------------------
# Coverage of the search box


@pytest.fixture
def small_csv(tmp_path) -> Population:
    # Bounding box x [-50, -10] km, y [-20, 15] km.
    text = "x_m,y_m,residents\n-50000,0,1\n-10000,0,1\n-30000,-20000,1\n-30000,15000,1\n-20000,5000,3\n"
    return read_csv(write(tmp_path, text, "small.csv"))


def test_coverage_shortfall_by_hand(small_csv):
    assert small_csv.extent_m == (-50000.0, -10000.0, -20000.0, 15000.0)
    # Shrunk by 5 km: x [-45, -15] km, y [-15, 10] km; the box is x [-75, 0] km, y [-25, 25] km.
    assert coverage_shortfall(small_csv, DEFAULT_BOX, 5000.0) == {
        "x_min_m": 30000.0,
        "x_max_m": 15000.0,
        "y_min_m": 10000.0,
        "y_max_m": 15000.0,
    }
    assert list(coverage_shortfall(small_csv, DEFAULT_BOX, 0.0)) == ["x_min_m", "x_max_m", "y_min_m", "y_max_m"]
    box = {"x_min_m": -48000.0, "x_max_m": -12000.0, "y_min_m": -19000.0, "y_max_m": 14000.0, "h_max_m": 0.0}
    assert coverage_shortfall(small_csv, box, 0.0) == {}
    expected = {"x_min_m": 500.0, "x_max_m": 500.0, "y_min_m": 1500.0, "y_max_m": 1500.0}
    assert coverage_shortfall(small_csv, box, 2500.0) == expected


def test_coverage_shortfall_builtin_edges():
    pop = builtin_map("baseline")
    assert coverage_shortfall(pop, DEFAULT_BOX, 5000.0) == {}
    assert coverage_shortfall(pop, DEFAULT_BOX, 6000.0) == {"x_min_m": 1000.0, "y_min_m": 1000.0, "y_max_m": 1000.0}
    assert coverage_shortfall(pop, {**DEFAULT_BOX, "x_max_m": 7500.0}, 5000.0) == {"x_max_m": 2500.0}


def test_coverage_shortfall_bad_box(small_csv):
    with pytest.raises(InputError, match=r"box\.y_max_m: missing"):
        coverage_shortfall(small_csv, {"x_min_m": 0.0, "x_max_m": 1.0, "y_min_m": 0.0}, 0.0)
    with pytest.raises(InputError, match=r"box\.x_min_m: .* is above box\.x_max_m"):
        coverage_shortfall(small_csv, {**DEFAULT_BOX, "x_min_m": 1.0}, 0.0)
    with pytest.raises(InputError, match=r"population\.margin_m: must be >= 0"):
        coverage_shortfall(small_csv, DEFAULT_BOX, -1.0)


def test_warn_if_box_uncovered(small_csv):
    with pytest.warns(CoverageWarning) as record:
        warn_if_box_uncovered(small_csv, DEFAULT_BOX, 5000.0)
    messages = [str(w.message) for w in record]
    assert len(messages) == 4
    assert messages[0] == (
        f"population {small_csv.name!r} does not cover the search box with the 5.0 km margin: "
        "the box (parameterization.box.x_min_m) reaches 30.0 km beyond the data before the threshold "
        "(the side the approach comes from, x < 0); the optimiser may route round the edge of the data, "
        "where nobody is counted (narrow the box or set population.clip_box=true; docs/model.md section 10)"
    )
    for words, distance in (("beyond the threshold", "15.0 km"), ("right of the extended centreline", "10.0 km"),
                            ("left of the extended centreline", "15.0 km")):
        assert any(f"reaches {distance} beyond the data {words}" in m for m in messages)
    assert not any(w in m for m in messages for w in ("west", "east", "north", "south"))  # no compass
    box = {**DEFAULT_BOX, "x_min_m": -45000.0, "x_max_m": -15000.0, "y_min_m": -15000.0, "y_max_m": 10012.5}
    with pytest.warns(CoverageWarning, match=r"y_max_m\) reaches 12\.5 m beyond the data left of"):
        warn_if_box_uncovered(small_csv, box, 5000.0)


def test_coverage_words_on_a_runway_landing_south(small_csv):
    # a runway landing 183 deg true: the approach comes from the north (003 deg), the aircraft's
    # left is east (093 deg), its right west (273 deg), past the runway south (183 deg)
    from jaxarrival.geo import RunwayFrame

    frame = RunwayFrame(52.3627, 4.7119, -4.0, 183.0, "EHAM 18R")
    with pytest.warns(CoverageWarning) as record:
        warn_if_box_uncovered(small_csv, DEFAULT_BOX, 5000.0, frame)
    messages = [str(w.message) for w in record]
    expected = ("before the threshold (the side the approach comes from, x < 0), to the north (003 deg true) of EHAM 18R",
                "beyond the threshold (past the runway, x > 0), to the south (183 deg true) of EHAM 18R",
                "right of the extended centreline (as the aircraft lands, y < 0), to the west (273 deg true) of EHAM 18R",
                "left of the extended centreline (as the aircraft lands, y > 0), to the east (093 deg true) of EHAM 18R")
    for m, words in zip(messages, expected):
        assert f"beyond the data {words};" in m


def test_no_warning_when_covered():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name in BUILTIN_MAPS:
            warn_if_box_uncovered(builtin_map(name), DEFAULT_BOX, 5000.0)
