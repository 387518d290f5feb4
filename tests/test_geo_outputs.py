"""Geographic outputs: trajectory.geojson and contours.geojson against RFC 7946's structure,
route.kml parsed back, map.html drawn offline in headless Chromium, and one runway-scenario run
end to end through the optimize CLI."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from jaxarrival.geo import RunwayFrame
from jaxarrival.geo.export import contours_geojson, route_kml, trajectory_geojson
from jaxarrival.io.rundir import read_route_kml

FRAME = RunwayFrame(51.464957, -0.434048, 77 * 0.3048, 270.0, "EGLL 27L")


# --------------------------------------------------------------------------------------------
# RFC 7946 structure (sections 3.1-3.3), checked by hand


def _position(p, where):
    assert isinstance(p, list) and len(p) in (2, 3), where
    assert all(isinstance(v, (int, float)) and math.isfinite(v) for v in p), where
    assert -180.0 <= p[0] <= 180.0 and -90.0 <= p[1] <= 90.0, where


def _ring_area(ring):
    a = np.asarray(ring)[:, :2]
    return 0.5 * float(np.sum(a[:-1, 0] * a[1:, 1] - a[1:, 0] * a[:-1, 1]))


def _polygon(rings, where):
    assert isinstance(rings, list) and rings, where
    for i, ring in enumerate(rings):
        assert len(ring) >= 4 and ring[0] == ring[-1], f"{where}: ring {i} not closed"  # 3.1.6
        for p in ring:
            _position(p, where)
        assert (_ring_area(ring) > 0) == (i == 0), f"{where}: ring {i} against the right-hand rule"


def check_geometry(g, where="geometry"):
    assert isinstance(g, dict) and set(g) == {"type", "coordinates"}, where
    t, c = g["type"], g["coordinates"]
    if t == "Point":
        _position(c, where)
    elif t == "LineString":
        assert len(c) >= 2, where
        for p in c:
            _position(p, where)
    elif t == "Polygon":
        _polygon(c, where)
    elif t == "MultiPolygon":
        assert isinstance(c, list), where
        for k, poly in enumerate(c):
            _polygon(poly, f"{where}[{k}]")
    else:
        raise AssertionError(f"{where}: unexpected type {t}")


def check_feature_collection(fc):
    assert fc["type"] == "FeatureCollection" and isinstance(fc["features"], list)
    assert "crs" not in fc  # RFC 7946 removed it: WGS 84 always
    for i, f in enumerate(fc["features"]):
        assert f["type"] == "Feature" and "geometry" in f and "properties" in f
        assert f["properties"] is None or isinstance(f["properties"], dict)
        check_geometry(f["geometry"], f"feature {i}")
    json.dumps(fc, allow_nan=False)  # no NaN / Infinity: not JSON


def columns(k=30, fuel=False):
    s = np.linspace(0.0, 1.0, k)
    cols = {"t_s": 400.0 * s, "distance_m": 50000.0 * s, "x_m": -50000.0 + 40000.0 * s,
            "y_m": 8000.0 * np.sin(3.0 * s), "h_m": 3000.0 - 2400.0 * s, "v_i_kt": 250.0 - 100.0 * s,
            "v_t_kt": 280.0 - 120.0 * s, "gamma_deg": -2.0 + 0 * s, "chi_deg": 10.0 * np.cos(3 * s),
            "mu_deg": 5.0 * s, "alpha_deg": 4.0 + s, "thrust_per_engine_lbf": 3000.0 + 100 * s,
            "configuration": np.array(["clean"] * 10 + ["flaps 5"] * 10 + ["flaps 20"] * (k - 20)),
            "configuration_index": np.array([0] * 10 + [1] * 10 + [2] * (k - 20))}
    if fuel:
        cols["fuel_kg"] = 800.0 * s
    return cols


@pytest.mark.parametrize("fuel", [False, True])
def test_trajectory_geojson(fuel):
    cols = columns(fuel=fuel)
    fc = trajectory_geojson(FRAME, cols, properties={"awakenings": 12.5, "max_violation": math.inf})
    check_feature_collection(fc)
    line, points = fc["features"][0], fc["features"][1:]
    assert line["geometry"]["type"] == "LineString" and len(points) == len(cols["x_m"])
    coords = np.asarray(line["geometry"]["coordinates"])
    x, y = FRAME.from_lonlat(coords[:, 0], coords[:, 1])
    assert np.max(np.hypot(x - cols["x_m"], y - cols["y_m"])) < 1e-6  # the same route
    assert np.allclose(coords[:, 2], cols["h_m"] + FRAME.elevation_m, rtol=0, atol=1e-9)  # altitude MSL
    props = line["properties"]
    assert props["awakenings"] == 12.5 and props["max_violation"] is None  # inf is not JSON
    assert props["configuration"][0] == "clean" and props["v_i_kt"][-1] == pytest.approx(150.0)
    assert ("fuel_kg" in props) == fuel and ("fuel_kg" in points[5]["properties"]) == fuel
    assert points[5]["properties"]["t_s"] == pytest.approx(cols["t_s"][5])


def test_route_kml_parses_back():
    import xml.etree.ElementTree as ET

    cols = columns()
    text = route_kml(FRAME, cols)
    root = ET.fromstring(text)
    assert root.tag == "{http://www.opengis.net/kml/2.2}kml"
    ns = {"k": "http://www.opengis.net/kml/2.2"}
    assert root.find(".//k:LineString/k:altitudeMode", ns).text == "absolute"
    path = FRAME.name.replace(" ", "_") + ".kml"
    import pathlib
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        p = pathlib.Path(d) / path
        p.write_text(text)
        back = read_route_kml(p)
    fc = trajectory_geojson(FRAME, cols)
    assert np.array_equal(back, np.asarray(fc["features"][0]["geometry"]["coordinates"]))


def radial_grid():
    x = np.linspace(-40000.0, 10000.0, 101)
    y = np.linspace(-25000.0, 25000.0, 101)
    gx, gy = np.meshgrid(x, y)
    r = np.hypot(gx + 15000.0, gy)
    return x, y, 100.0 - 20.0 * np.log10(np.maximum(r, 1.0) / 100.0), r


def test_contours_are_the_level_circles():
    x, y, level, r = radial_grid()
    # a ring-shaped field too: high between 3 and 6 km from a point: a polygon with a hole
    ring = np.where((r > 3000.0) & (r < 6000.0), 90.0, 50.0)
    fc = contours_geojson(FRAME, x, y, {"sel_db": (level, [70.0, 80.0, 150.0]), "lamax_db": (ring, [85.0])})
    check_feature_collection(fc)
    by = {(f["properties"]["metric"], f["properties"]["level_db"]): f for f in fc["features"]}
    for lv in (70.0, 80.0):
        polys = by[("sel_db", lv)]["geometry"]["coordinates"]
        assert len(polys) == 1 and len(polys[0]) == 1
        lon, lat = np.asarray(polys[0][0]).T
        px, py = FRAME.from_lonlat(lon, lat)
        radius = 100.0 * 10 ** ((100.0 - lv) / 20.0)  # 3 162 m and 1 000 m
        assert np.allclose(np.hypot(px + 15000.0, py), radius, rtol=0.02)
    assert by[("sel_db", 150.0)]["geometry"]["coordinates"] == []  # never reached
    holed = by[("lamax_db", 85.0)]["geometry"]["coordinates"]
    assert len(holed) == 1 and len(holed[0]) == 2  # outer ring and its hole


# --------------------------------------------------------------------------------------------
# map.html in a real browser

CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync")


def chromium():
    exe = next((shutil.which(n) for n in ("chromium", "chromium-browser") if shutil.which(n)), None)
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("CI: chromium is not installed (.ci/run installs Debian's chromium)")
        pytest.skip("chromium is not installed (apt-get install chromium); CI runs this test")
    return exe


def rendered_dom(html_path, tmp_path):
    """The page's DOM after its scripts ran, from headless Chromium (no network needed)."""
    out = subprocess.run([chromium(), *CHROMIUM_FLAGS, f"--user-data-dir={tmp_path / 'chromium-profile'}",
                          "--virtual-time-budget=5000", "--dump-dom", html_path.resolve().as_uri()],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    return out.stdout


def check_map_dom(dom, n_observers, configurations, extent=False):
    from jaxarrival.geo.webmap import CONFIGURATION_COLOURS, EXTENT_DASH, KEY_ID, LAYER_NAMES

    assert "leaflet-container" in dom  # Leaflet ran
    for name in ("population", "route", "sel_db") + (("extent",) if extent else ()):
        assert f"<span> {LAYER_NAMES[name]}</span>" in dom, name  # in the layer control
    # the route: one drawn path per flap configuration, in its colour
    for i in configurations:
        assert f'stroke="{CONFIGURATION_COLOURS[i]}"' in dom, i
    assert dom.count('fill="#555555"') == n_observers  # one circle per observer
    assert 'class="leaflet-interactive"' in dom
    # the key: the same colours, the population's shades, the contour levels
    assert f'id="{KEY_ID}"' in dom
    for i in configurations:
        assert f'data-index="{i}"' in dom and f'data-colour="{CONFIGURATION_COLOURS[i]}"' in dom, i
    assert 'data-key="population"' in dom and 'data-key="contour" data-metric="sel_db"' in dom
    if extent:
        assert f'stroke-dasharray="{EXTENT_DASH}"' in dom and 'data-key="extent"' in dom


EXTENT = [(-1.1, 51.15), (0.3, 51.15), (0.3, 51.75), (-1.1, 51.75), (-1.1, 51.15)]
"""A closed lon/lat ring around the map's observers: where the test's population data ends."""


def map_inputs():
    x, y, level, _ = radial_grid()
    contours = contours_geojson(FRAME, x, y, {"sel_db": (level, [70.0, 80.0, 150.0]),
                                              "lamax_db": (level - 10, [65.0])})  # SEL 150 dB: never reached
    gx, gy = np.meshgrid(np.linspace(-60000, 5000, 8), np.linspace(-20000, 20000, 6))
    residents = np.arange(1.0, gx.size + 1) ** 1.5
    residents[[3, 17]] = 0.0  # nobody there: not drawn
    return contours, {"x_m": gx.ravel(), "y_m": gy.ravel(), "residents": residents}


@pytest.fixture
def map_page(tmp_path):
    from jaxarrival.geo.webmap import make_map

    contours, obs = map_inputs()
    page = tmp_path / "map.html"
    page.write_text(make_map(FRAME, columns(), obs, contours, title="test", extent_lonlat=EXTENT))
    return page, int(np.count_nonzero(obs["residents"]))


def test_map_html_needs_no_network_for_its_layers(map_page):
    import re

    text = map_page[0].read_text()
    assert not re.findall(r"<script[^>]+src=|<link[^>]+href=", text)  # nothing fetched but tiles
    assert "tile.openstreetmap.org" in text
    # nor by a stylesheet (a font, an import) or a tile layer: the key and its swatches included
    fetched = re.findall(r"""url\(\s*['"]?(https?://[^'")\s]+)|@import\s+['"]?(https?://[^'";\s]+)""", text)
    assert not fetched, fetched[:3]
    tiles = re.findall(r"L\.tileLayer\(\s*\"([^\"]+)\"", text)
    assert tiles == ["https://tile.openstreetmap.org/{z}/{x}/{y}.png"]
    assert len(map_key(text)) > 5 and "d3.js" not in text and "d3.min.js" not in text  # no branca key


def test_map_html_in_headless_chromium(map_page, tmp_path):
    page, n = map_page
    check_map_dom(rendered_dom(page, tmp_path), n, configurations=(0, 1, 2), extent=True)


# map.html read as text (no browser): what the layers draw, and what the key says they are


def map_key(text):
    """The key's rows: [(data-key, {attribute: value}, text)] of each element with a data-key."""
    from html.parser import HTMLParser

    class Key(HTMLParser):
        def __init__(self):
            super().__init__()
            self.rows, self.open_ = [], []  # open_: each open element's row, None if not a key row

        def handle_starttag(self, tag, attrs):
            a = dict(attrs)
            self.open_.append(len(self.rows) if "data-key" in a else None)
            if "data-key" in a:
                self.rows.append([a["data-key"], a, ""])

        def handle_endtag(self, tag):
            if self.open_:
                self.open_.pop()

        def handle_data(self, data):
            for i in self.open_:
                if i is not None:
                    self.rows[i][2] += data

    k = Key()
    k.feed(text[text.index("<body>"):text.index("<script", text.index("<body>"))])
    return [(kind, a, t.strip()) for kind, a, t in k.rows]


def drawn_layers(text):
    """What the page's script draws, read from folium's output: [{kind, layer (its name in the
    layer control), latlngs, options, tooltip}] of each circle marker and polyline, and
    [{layer, style, features}] of each GeoJSON layer."""
    import re

    names = dict((v, k) for k, v in re.findall(r'"([^"]+)" : (feature_group_\w+),', text))
    tips = dict(re.findall(r"(\w+)\.bindTooltip\(\s*`<div>\s*(.*?)\s*</div>`", text, re.S))
    marks = []
    for var, kind, latlngs, options, group in re.findall(
            r"var (\w+) = L\.(circleMarker|polyline)\(\s*(\[.*?\]),\s*(\{.*?\})\s*\)\.addTo\((\w+)\)", text, re.S):
        marks.append({"kind": kind, "layer": names.get(group), "latlngs": json.loads(latlngs),
                      "options": json.loads(options), "tooltip": tips.get(var)})
    # the population: one loop over [lat, lon, fill opacity, residents shown] rows, a circle each
    for group, options, rows in re.findall(r"\}\)\((feature_group_\w+), (\{.*?\}), (\[.*?\])\);", text, re.S):
        for lat, lon, opacity, shown in json.loads(rows):
            marks.append({"kind": "circleMarker", "layer": names.get(group), "latlngs": [lat, lon],
                          "options": {**json.loads(options), "fillOpacity": opacity},
                          "tooltip": f"{shown} residents"})
    styles = dict(re.findall(r"function (geo_json_\w+)_styler\(feature\).*?return (\{.*?\});", text, re.S))
    data = dict(re.findall(r"(geo_json_\w+)_add\((\{.*?\})\);\n", text))
    groups = dict(re.findall(r"(geo_json_\w+)\.addTo\((feature_group_\w+)\)", text))
    shapes = [{"layer": names.get(groups[v]), "style": json.loads(styles[v]),
               "features": json.loads(data[v])["features"]} for v in styles]
    return marks, shapes


def test_map_key_lists_each_configuration_flown_in_its_colour():
    from jaxarrival.geo.webmap import make_map

    contours, obs = map_inputs()
    late = columns()  # a second route of a night: clean, flaps 5, then flaps 30 (index 3)
    late["configuration"] = np.array(["clean"] * 10 + ["flaps 5"] * 10 + ["flaps 30"] * 10)
    late["configuration_index"] = np.array([0] * 10 + [1] * 10 + [3] * 10)
    for route, flown in ((columns(), ["clean", "flaps 5", "flaps 20"]),
                         ([("early", columns()), ("late", late)], ["clean", "flaps 5", "flaps 20", "flaps 30"])):
        text = make_map(FRAME, route, obs, contours)
        marks, _ = drawn_layers(text)
        drawn = {(m["tooltip"].split(" m to ")[0].rsplit(": ", 1)[0].split(": ")[-1], m["options"]["color"])
                 for m in marks if m["kind"] == "polyline" and "(by flap configuration)" in (m["layer"] or "")}
        key = [(a["data-name"], a["data-colour"], t) for kind, a, t in map_key(text) if kind == "configuration"]
        assert [n for n, _, _ in key] == flown  # once each, clean first
        assert {(n, c) for n, c, _ in key} == drawn  # the colour each was drawn in
        assert all(t == n for n, _, t in key)  # the name shown


def test_map_key_states_each_contour_level_in_its_colour(map_page):
    text = map_page[0].read_text()
    _, shapes = drawn_layers(text)
    drawn = {(f["properties"]["metric"], f["properties"]["level_db"], s["style"]["color"])
             for s in shapes for f in s["features"]}
    assert {(m, lv) for m, lv, _ in drawn} == {("sel_db", 70.0), ("sel_db", 80.0), ("lamax_db", 65.0)}
    key = {(a["data-metric"], float(a["data-level"]), a["data-colour"]): t
           for kind, a, t in map_key(text) if kind == "contour"}
    contours, _ = map_inputs()
    assert {(m, lv) for m, lv, _ in key} == {(f["properties"]["metric"], f["properties"]["level_db"])
                                             for f in contours["features"]}  # each level given, once
    assert drawn <= set(key)  # in the colour its layer draws
    assert key[next(k for k in key if k[:2] == ("sel_db", 70.0))] == "70 dB(A)"
    assert key[next(k for k in key if k[:2] == ("sel_db", 150.0))] == "150 dB(A) (not reached)"
    assert len({c for m, _, c in key if m == "sel_db"}) == 3  # one colour per level


def test_map_key_population_scale_is_the_circles_shading(map_page):
    text = map_page[0].read_text()
    _, obs = map_inputs()
    marks, _ = drawn_layers(text)
    circles = [m for m in marks if m["kind"] == "circleMarker" and m["layer"] == "Population"]
    opacity = np.array([m["options"]["fillOpacity"] for m in circles])
    res = obs["residents"][obs["residents"] > 0]  # drawn in order, those with nobody left out
    assert len(circles) == res.size
    assert [m["tooltip"] for m in circles] == [f"{r:.0f} residents" for r in res]
    lon, lat = FRAME.to_lonlat(obs["x_m"][obs["residents"] > 0], obs["y_m"][obs["residents"] > 0])
    assert [m["latlngs"] for m in circles] == [[a, o] for a, o in zip(lat.tolist(), lon.tolist())]
    assert {(m["options"]["radius"], m["options"]["weight"], m["options"]["fillColor"]) for m in circles} \
        == {(3, 0, "#555555")}
    key = [(float(a["data-residents"]), float(a["data-opacity"]), t)
           for kind, a, t in map_key(text) if kind == "population"]
    values = np.array([v for v, _, _ in key])
    assert values[0] == res.min() and values[-1] == res.max() and np.all(np.diff(values) > 0)
    order = np.argsort(res)
    # each shade in the key is the one a circle of that many residents is drawn in
    assert np.allclose([o for _, o, _ in key], np.interp(values, res[order], opacity[order]), rtol=0, atol=1e-12)
    assert key[-1][1] == opacity.max() and key[0][1] == opacity.min()
    assert key[-1][2] == f"{res.max():,.0f}"  # the number shown
    assert "residents per observer/cell" in text


def test_map_draws_the_population_data_extent(map_page):
    from jaxarrival.geo.webmap import LAYER_NAMES, make_map

    text = map_page[0].read_text()
    marks, _ = drawn_layers(text)
    ring = [m for m in marks if m["layer"] == LAYER_NAMES["extent"]]
    assert len(ring) == 1 and ring[0]["kind"] == "polyline" and ring[0]["options"]["dashArray"]
    assert not ring[0]["options"]["fill"]
    assert [(lon, lat) for lat, lon in ring[0]["latlngs"]] == EXTENT  # the ring given, lon/lat swapped back
    extent = [t for kind, _, t in map_key(text) if kind == "extent"]
    assert extent == ["population data ends here: outside it nobody is counted"]
    contours, obs = map_inputs()
    note = "the route flies 4.2 NM, 95 s outside the population data"
    text = make_map(FRAME, columns(), obs, contours, extent_lonlat=EXTENT[:-1], outside_note=note)
    marks, _ = drawn_layers(text)
    ring = [m for m in marks if m["layer"] == LAYER_NAMES["extent"]]
    assert [(lon, lat) for lat, lon in ring[0]["latlngs"]] == EXTENT  # an open ring is closed
    assert [t for kind, _, t in map_key(text) if kind == "outside-note"] == [note]
    text = make_map(FRAME, columns(), obs, contours)  # no extent, no note: neither drawn nor keyed
    assert LAYER_NAMES["extent"] not in text
    assert not [k for k in map_key(text) if k[0] in ("extent", "outside-note")]


def test_write_geographic_passes_the_extent_to_the_map(tmp_path):
    from types import SimpleNamespace

    from jaxarrival.geo.webmap import LAYER_NAMES
    from jaxarrival.io.rundir import write_geographic

    x, y, level, _ = radial_grid()
    _, obs = map_inputs()
    pop = SimpleNamespace(x_m=obs["x_m"], y_m=obs["y_m"], residents=obs["residents"])
    geo = SimpleNamespace(sel_levels_db=[70.0], lamax_levels_db=[65.0], map_html=True)
    note = "the route flies 4.2 NM, 95 s outside the population data"
    write_geographic(tmp_path, FRAME, columns(), pop, x, y, level, level - 10, geo, {"awakenings": 1.0},
                     extent_lonlat=EXTENT, outside_note=note)
    text = (tmp_path / "map.html").read_text()
    ring = [m for m in drawn_layers(text)[0] if m["layer"] == LAYER_NAMES["extent"]]
    assert [(lon, lat) for lat, lon in ring[0]["latlngs"]] == EXTENT
    assert [t for kind, _, t in map_key(text) if kind == "outside-note"] == [note]


# --------------------------------------------------------------------------------------------
# End to end: a runway, a lon/lat raster, one command, the files


@pytest.mark.slow
def test_runway_run_writes_geographic_files(tmp_path):
    rasterio = pytest.importorskip("rasterio")
    from rasterio.transform import Affine

    from jaxarrival.io.rundir import read_geojson, read_result

    values = np.full((16, 42), 2000.0)  # 0.05 deg cells from 0.75 W to 1.35 E, 51.05 N to 51.85 N
    values[7:9, 10:25] = 0.0
    tif = tmp_path / "pop_lonlat.tif"
    with rasterio.open(tif, "w", driver="GTiff", height=16, width=42, count=1, dtype="float32",
                       crs="EPSG:4326", transform=Affine(0.05, 0, -0.75, 0, -0.05, 51.85), nodata=-1) as ds:
        ds.write(values.astype("float32"), 1)
    run = tmp_path / "run"
    cmd = [sys.executable, "-m", "jaxarrival.optimize", "scenario=runway", "population=geographic",
           f"population.path={tif}", "optimizer=small", "optimizer.generations=2",
           "optimizer.polish.enabled=false", "figures=false", "geo_outputs.contour_step_m=2500",
           f"hydra.run.dir={run}"]  # small: the files are the point here, not the optimum
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    res = read_result(run)
    assert res["population"]["residents"] == float(values.sum())  # counts kept
    # the runway read, the data's outline (the raster's corners among its points), the detour
    assert res["runway"]["name"] == "EGLL 27L" and res["runway"]["course_true_deg"] == 270.0
    assert json.loads((run / "config.json").read_text())["runway"]["latitude_deg"] == 51.464957
    ring = np.asarray(res["population"]["footprint_m"])
    lon, lat = FRAME.to_lonlat(ring[:, 0], ring[:, 1])
    assert (lon.min(), lon.max(), lat.min(), lat.max()) == pytest.approx((-0.75, 1.35, 51.05, 51.85), abs=1e-9)
    assert res["outside_population_data"]["segments"] == 0  # the raster covers the whole box
    d = res["detour"]
    assert d["route"]["flight_time_s"] == res["flight_time_s"]
    assert d["extra"]["flight_time_s"] == pytest.approx(res["flight_time_s"] - d["straight_line"]["flight_time_s"])
    assert "established" in res["constraint_report"] and res["constraint_report"]["established"] is not None
    traj = read_geojson(run / "trajectory.geojson")
    check_feature_collection(traj)
    check_feature_collection(read_geojson(run / "contours.geojson"))
    kml = read_route_kml(run)
    assert np.array_equal(kml, np.asarray(traj["features"][0]["geometry"]["coordinates"]))
    # the route ends at the glide-slope intercept, 2 000 ft above the threshold, on the centreline
    end = traj["features"][0]["geometry"]["coordinates"][-1]
    x, y = FRAME.from_lonlat(end[0], end[1])
    assert (float(x), float(y)) == pytest.approx((-11341.06, 0.0), abs=0.5)
    assert end[2] == pytest.approx(2000 * 0.3048 + FRAME.elevation_m, abs=1e-6)
    idx = sorted(set(traj["features"][0]["properties"]["configuration"]))
    names = res["configuration_names"]
    dom = rendered_dom(run / "map.html", tmp_path)
    check_map_dom(dom, int(np.count_nonzero(values)), configurations=[names.index(n) for n in idx])


# --------------------------------------------------------------------------------------------
# The contour grid at the report's precision; warnings once


def test_contour_grid_is_float64_without_warnings(model_for):
    import warnings

    import jax

    from jaxarrival.cli.optimize import contour_levels
    from jaxarrival.evaluate import evaluate_trajectory, straight_line_control_points

    typed, model = model_for("scenario=runway", "parameterization.nodes=21")
    cp = straight_line_control_points(model, 6)
    with jax.enable_x64(False), warnings.catch_warnings(record=True) as caught:  # as a command runs
        warnings.simplefilter("always")
        gx, gy, sel, lamax = contour_levels(typed.parameterization.box, 20000.0, cp, model, 21)
    assert not caught, [str(w.message) for w in caught]
    assert sel.dtype == np.float64 and lamax.dtype == np.float64 and sel.shape == (gy.size, gx.size)
    xx, yy = np.meshgrid(gx, gy)
    ref = evaluate_trajectory(cp, np.column_stack([xx.ravel(), yy.ravel(), np.ones(xx.size)]), model,
                              nodes=21, dtype=np.float64)
    assert np.array_equal(sel.ravel(), ref.sel_db) and np.array_equal(lamax.ravel(), ref.lamax_db)


def test_a_warning_prints_once():
    code = ("import warnings\n"
            "from jaxarrival.cli.common import one_line_warnings\n"
            "with one_line_warnings():\n"
            "    warnings.simplefilter('always')\n"
            "    for i in range(8):\n"
            "        warnings.warn('float64 requested, float32 given', UserWarning)\n"
            "    warnings.warn('another', UserWarning)\n")
    err = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120).stderr
    assert err.count("warning: float64 requested, float32 given") == 1 and err.count("warning: another") == 1, err


# --------------------------------------------------------------------------------------------
# The walkthrough of docs/howto/real-airport.md: a runway landing south, a census raster in its
# own coordinate system that stops short of the box (the shipped synthetic example)

EXAMPLES = Path(__file__).resolve().parent.parent / "jaxarrival" / "data" / "examples"


def walkthrough_run(tmp_path, name, *extra):
    cmd = [sys.executable, "-m", "jaxarrival.optimize", "scenario=ourairports",
           f"scenario.runway.runways_csv={EXAMPLES / 'runways_sample.csv'}", "scenario.runway.airport=EHAM",
           "scenario.runway.ident=18R", "population=geographic",
           f"population.path={EXAMPLES / 'ams_synthetic_rd_1km.asc'}", "optimizer=small",
           "optimizer.generations=2", "optimizer.polish.enabled=false", "pbn.enabled=false",
           "geo_outputs.contour_step_m=4000", f"hydra.run.dir={tmp_path / name}", *extra]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout + out.stderr, read_result_json(tmp_path / name)


def read_result_json(run):
    return json.loads((run / "result.json").read_text())


@pytest.mark.slow
def test_the_real_airport_walkthrough(tmp_path):
    log, res = walkthrough_run(tmp_path, "plain")
    # a runway landing 183 deg true: the side before the threshold is geographic north
    assert ("reaches 7.6 km beyond the data before the threshold (the side the approach comes from, x < 0), "
            "to the north (003 deg true) of EHAM 18R") in log
    assert "west side" not in log and "Explicitly requested dtype" not in log
    assert res["runway"]["name"] == "EHAM 18R" and res["runway"]["elevation_ft"] == -13.0
    start = res["runway"]["points"]["initial"]
    assert start["height_ft"] == pytest.approx(10000.0) and start["altitude_ft"] == pytest.approx(9987.0)
    assert start["angle_off_centreline_deg"] == pytest.approx(11.7)
    assert "against the straight line" in log and res["detour"]["straight_line"]["flight_time_s"] > 0
    # the figures are north up (longitude, latitude) with the file's name in the title
    assert (tmp_path / "plain" / "ground_track.png").is_file()
    page = (tmp_path / "plain" / "map.html").read_text()
    assert "population data ends here" in page
    # clipped to the data: the box's approach side moves in, and the warning goes
    log2, clipped = walkthrough_run(tmp_path, "clipped", "population.clip_box=true")
    assert "does not cover the search box" not in log2
    assert clipped["search_box_m"]["x_min_m"] > -75000.0 + 7000.0
    assert clipped["outside_population_data"]["segments"] == 0
