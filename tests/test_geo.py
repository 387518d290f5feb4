"""A real airport: the runway frame on the Earth (pyproj), OurAirports runways, the scenario from a
runway, populations in any coordinate system, the established-on-final terminal condition."""

from __future__ import annotations

import math

import numpy as np
import pytest

from jaxarrival.config import load_config
from jaxarrival.geo.scenario import scenario_end_points
from jaxarrival.errors import InputError
from jaxarrival.geo import RunwayFrame, read_runway
from jaxarrival.units import FT_TO_M, NM_TO_M

from helpers import RUNWAYS_HEADER as HEADER, RUNWAYS_EGLL_ROW as EGLL_ROW

pyproj = pytest.importorskip("pyproj")
GEOD = pyproj.Geod(ellps="WGS84")
# two rows of the OurAirports table (2026-08-22 snapshot) and one with its headings removed
ROWS = (EGLL_ROW +
        '244970,3622,"KJFK",10000,200,"PEM",1,0,"13L",40.657799,-73.790199,13,121,905,"31R",40.6437,-73.7593,13,301,1030\n'
        '1,1,"XNOH",1000,10,"ASP",1,0,"18",47.0,8.0,1000,,,"36",46.99,8.0,1000,,\n')


@pytest.fixture
def runways_csv(tmp_path):
    p = tmp_path / "runways.csv"
    p.write_text(HEADER + ROWS)
    return p


def expected_xy(frame: RunwayFrame, lon, lat):
    """Independent of the projection: the geodesic azimuth and distance from the threshold."""
    az, _, d = GEOD.inv(np.full_like(lon, frame.longitude_deg), np.full_like(lat, frame.latitude_deg), lon, lat)
    b = np.radians(np.asarray(az) - frame.course_true_deg)
    return d * np.cos(b), -d * np.sin(b)


# --------------------------------------------------------------------------------------------
# The frame


def test_frame_axes_follow_the_runway_course():
    f = RunwayFrame(51.464957, -0.434048, 23.47, 270.0, "EGLL 27L")
    # a point 10 km beyond the threshold in the landing direction (west) is at x = +10 km
    lon, lat, _ = GEOD.fwd(f.longitude_deg, f.latitude_deg, 270.0, 10000.0)
    x, y = f.from_lonlat(lon, lat)
    assert x == pytest.approx(10000.0, abs=1e-6) and y == pytest.approx(0.0, abs=1e-6)
    # 5 km to the south is to the left of an aircraft flying west: +y
    lon, lat, _ = GEOD.fwd(f.longitude_deg, f.latitude_deg, 180.0, 5000.0)
    x, y = f.from_lonlat(lon, lat)
    assert x == pytest.approx(0.0, abs=1e-6) and y == pytest.approx(5000.0, abs=1e-6)
    # the approach (east of the threshold) is at x < 0
    assert f.bearing_distance(90.0, 20000.0)[0] == pytest.approx(-20000.0, abs=1e-6)


@pytest.mark.parametrize("course", [0.0, 37.5, 121.0, 301.0])
def test_frame_keeps_geodesic_distance_and_azimuth_and_round_trips(course):
    f = RunwayFrame(40.63, -73.78, 4.0, course)
    rng = np.random.default_rng(0)
    az, dist = rng.uniform(0, 360, 50), rng.uniform(100, 90000, 50)
    lon, lat, _ = GEOD.fwd(np.full(50, f.longitude_deg), np.full(50, f.latitude_deg), az, dist)
    x, y = f.from_lonlat(lon, lat)
    ex, ey = expected_xy(f, lon, lat)
    assert np.max(np.hypot(x - ex, y - ey)) < 1e-3
    lon2, lat2 = f.to_lonlat(x, y)
    assert np.max(np.abs(lon2 - lon)) < 1e-9 and np.max(np.abs(lat2 - lat)) < 1e-9


def test_frame_checks_its_numbers():
    with pytest.raises(InputError, match="latitude_deg"):
        RunwayFrame(95.0, 0.0, 0.0, 90.0)
    with pytest.raises(InputError, match="course_true_deg"):
        RunwayFrame(45.0, 0.0, 0.0, math.nan)
    assert RunwayFrame(45.0, 0.0, 0.0, -90.0).course_true_deg == 270.0


# --------------------------------------------------------------------------------------------
# OurAirports runways


def test_read_runway_ends(runways_csv):
    f = read_runway(runways_csv, "egll", "27l")
    assert (f.latitude_deg, f.longitude_deg, f.course_true_deg, f.name) == (51.464957, -0.434048, 270.0, "EGLL 27L")
    assert f.elevation_m == pytest.approx(77 * FT_TO_M)
    # 13L: threshold displaced 905 ft along the 121 deg course from the runway's end
    f = read_runway(runways_csv, "KJFK", "13L")
    az, _, d = GEOD.inv(-73.790199, 40.657799, f.longitude_deg, f.latitude_deg)
    assert d == pytest.approx(905 * FT_TO_M, abs=1e-6) and az == pytest.approx(121.0, abs=1e-6)
    assert f.course_true_deg == 121.0
    # the runway ahead of a threshold: length_ft less its end's displacement; 27L none displaced
    assert f.run_ahead_m == pytest.approx((10000 - 905) * FT_TO_M)
    assert read_runway(runways_csv, "EGLL", "27L").run_ahead_m == pytest.approx(12001 * FT_TO_M)
    # the he_ end: its own heading and displacement
    f = read_runway(runways_csv, "KJFK", "31R")
    assert f.course_true_deg == 301.0
    # no heading in the file: the geodesic azimuth to the other end (due south)
    f = read_runway(runways_csv, "XNOH", "18")
    assert f.course_true_deg == pytest.approx(180.0, abs=1e-9)


@pytest.mark.parametrize("airport, ident, part", [
    ("EGXX", "27L", "no runway of airport 'EGXX'"),
    ("EGLL", "27R", "has no runway end '27R'.*it has: 09R, 27L"),
])
def test_read_runway_errors(runways_csv, airport, ident, part):
    with pytest.raises(InputError, match=part):
        read_runway(runways_csv, airport, ident)


def test_read_runway_file_errors(tmp_path):
    with pytest.raises(InputError, match="not found"):
        read_runway(tmp_path / "nope.csv", "EGLL", "27L")
    bad = tmp_path / "bad.csv"
    bad.write_text("airport_ident,le_ident\nEGLL,27L\n")
    with pytest.raises(InputError, match="lacks column 'le_latitude_deg'"):
        read_runway(bad, "EGLL", "27L")


# --------------------------------------------------------------------------------------------
# The scenario from a runway


def test_runway_scenario_end_points():
    typed, _ = load_config("evaluate", ["scenario=runway"])
    ends = scenario_end_points(typed.scenario)
    f = ends.frame
    # the glide-slope intercept: tan(3 deg) * 11 341 m + 15.24 m = 609.6 m (docs/model.md section 1)
    assert ends.final.x_m == pytest.approx(-(609.6 - 15.24) / math.tan(math.radians(3.0)), rel=1e-12)
    assert ends.final.x_m == pytest.approx(-11341.0, abs=0.1)
    assert (ends.final.y_m, ends.final.h_ft) == (0.0, 2000.0)
    # the start: 31.9 NM at 11.7 deg clockwise off the extended centreline (101.7 deg true for a
    # runway landing 270 deg), 10 000 ft above the threshold
    lon, lat, _ = GEOD.fwd(f.longitude_deg, f.latitude_deg, 101.7, 31.9 * NM_TO_M)
    ex, ey = expected_xy(f, np.array([lon]), np.array([lat]))
    assert ends.initial.x_m == pytest.approx(float(ex[0]), abs=1e-3)
    assert ends.initial.y_m == pytest.approx(float(ey[0]), abs=1e-3)
    assert ends.initial.h_ft == pytest.approx(10000.0)
    # the start by a fix gives the same point
    fix = load_config("evaluate", ["scenario=runway", "scenario.initial.angle_off_centreline_deg=null",
                                   "scenario.initial.distance_nm=null", f"scenario.initial.latitude_deg={lat!r}",
                                   f"scenario.initial.longitude_deg={lon!r}"])[0]
    ini = scenario_end_points(fix.scenario).initial
    assert (ini.x_m, ini.y_m) == pytest.approx((ends.initial.x_m, ends.initial.y_m), abs=1e-6)


def test_start_is_placed_relative_to_the_runway_read(runways_csv):
    # the default start suits any runway: on KJFK 13L (121 deg true, 13 ft) it lies where it lies
    # for EGLL 27L in the runway frame, 10 000 ft above that threshold, not 10 000 ft above EGLL's
    egll = scenario_end_points(load_config("evaluate", ["scenario=runway"])[0].scenario)
    kjfk = scenario_end_points(load_config("evaluate", [
        "scenario=ourairports", f"scenario.runway.runways_csv={runways_csv}", "scenario.runway.airport=KJFK",
        "scenario.runway.ident=13L"])[0].scenario)
    assert (kjfk.initial.x_m, kjfk.initial.y_m) == pytest.approx((egll.initial.x_m, egll.initial.y_m), abs=1.0)
    d, a = 31.9 * NM_TO_M, math.radians(11.7)  # azimuthal equidistant: exact polar coordinates
    assert (kjfk.initial.x_m, kjfk.initial.y_m) == pytest.approx((-d * math.cos(a), d * math.sin(a)), abs=1e-6)
    assert kjfk.initial.h_ft == 10000.0
    # a true bearing, as before, places it by the compass: 101.7 deg from KJFK 13L is beside the runway
    with pytest.raises(InputError, match=r"scenario.initial.distance_nm: puts the initial point .* km (left|right) "
                                         r"of the extended centreline of KJFK 13L, outside the search box .*"
                                         r"runs 301 deg true \(north-west\) .*bearing_deg is a true bearing"):
        typed, _ = load_config("evaluate", [
            "scenario=ourairports", f"scenario.runway.runways_csv={runways_csv}", "scenario.runway.airport=KJFK",
            "scenario.runway.ident=13L", "scenario.initial.angle_off_centreline_deg=null",
            "scenario.initial.bearing_deg=101.7"])
        from jaxarrival.config.checks import check_model_config
        check_model_config(typed)
    # an altitude above mean sea level is taken from that runway's elevation
    alt = scenario_end_points(load_config("evaluate", [
        "scenario=ourairports", f"scenario.runway.runways_csv={runways_csv}", "scenario.runway.airport=KJFK",
        "scenario.runway.ident=13L", "scenario.initial.h_ft=null", "scenario.initial.altitude_ft=10013"])[0].scenario)
    assert alt.initial.h_ft == pytest.approx(10000.0)


def test_runway_scenario_from_ourairports(runways_csv):
    a = scenario_end_points(load_config("evaluate", ["scenario=runway"])[0].scenario)
    b = scenario_end_points(load_config("evaluate", [
        "scenario=ourairports", f"scenario.runway.runways_csv={runways_csv}", "scenario.runway.airport=EGLL",
        "scenario.runway.ident=27L"])[0].scenario)
    assert b.frame.name == "EGLL 27L"
    assert (b.initial.x_m, b.initial.y_m, b.final.x_m) == pytest.approx((a.initial.x_m, a.initial.y_m, a.final.x_m))


@pytest.mark.parametrize("overrides, part", [
    (["+scenario.initial.x_m=-50000"], "scenario.initial.x_m: a runway scenario places"),
    (["scenario.initial.latitude_deg=51.4"], "not both"),
    (["scenario.initial.distance_nm=80"], "scenario.initial.distance_nm: puts the initial point 145.1 km "
                                            "before the threshold and 30.0 km left of the extended centreline "
                                            "of EGLL 27L, outside the search box .the box reaches 75.0 km before"),
    (["scenario.initial.bearing_deg=101.7"], "true bearing or as angle_off_centreline_deg, not both"),
    (["scenario.initial.altitude_ft=10077"], "h_ft.* or its altitude above mean sea level .altitude_ft., not both"),
    (["scenario.initial.h_ft=null"], "scenario.initial.h_ft: give the start's height .* one of them"),
    (["scenario.initial.angle_off_centreline_deg=180"], "must be in .-180, 180."),
    (["scenario.final.glide_path_deg=12"], "scenario.final.glide_path_deg: must be in"),
    (["scenario.final.intercept_height_ft=40"], "intercept_height_ft: must be above"),
    (["scenario.runway.latitude_deg=null"], "scenario.runway.latitude_deg: required"),
    (["scenario.runway.airport=EGLL"], "not both"),
    (["constraints.established.heading_tolerance_deg=0"], "heading_tolerance_deg"),
])
def test_runway_scenario_errors(overrides, part):
    with pytest.raises(InputError, match=part):
        load_config("evaluate", ["scenario=runway", *overrides])


def test_paper_scenario_refuses_runway_keys():
    with pytest.raises(InputError, match="scenario.initial.bearing_deg: only a runway scenario"):
        load_config("evaluate", ["+scenario.initial.bearing_deg=90"])


def test_the_paper_scenario_is_unchanged(model_for):
    _, m = model_for()
    assert m.frame is None and m.atmosphere.elevation_m == 0.0
    assert m.end_points_m.tolist() == [[-57869.0, -11341.0], [12000.0, 0.0],
                                      [10000.0 * FT_TO_M, 2000.0 * FT_TO_M]]
    assert math.isinf(m.constraints.established_heading_max_rad)  # off: enabled null, no runway


def test_elevation_moves_the_isa_altitude():
    from jaxarrival.model.atmosphere import Atmosphere, tas_factor

    at = Atmosphere(171233.0, 288.0, 0.006496, 2.128, 1.225, 9.80665)
    h = np.array([0.0, 500.0, 3000.0])
    k_hi, dk_hi = tas_factor(h, at._replace(elevation_m=1600.0))
    k_sl, dk_sl = tas_factor(h + 1600.0, at)
    assert np.allclose(k_hi, k_sl, rtol=1e-15) and np.allclose(dk_hi, dk_sl, rtol=1e-15)


# --------------------------------------------------------------------------------------------
# Established on final (constraints.established)


def test_established_violation_by_hand():
    import jax.numpy as jnp

    from jaxarrival.model.dynamics import Constraints, violations

    class St:  # the fields violations() reads
        pass

    k = 5
    st = St()
    st.alpha_deg = jnp.zeros(k)
    st.thrust_n = jnp.zeros(k)
    st.mu_rad = jnp.zeros(k)
    st.flight_time_s = jnp.asarray(100.0)

    class Grid:
        alpha_min_deg, alpha_max_deg = -1.0, 1.0

    class Ac:  # an aircraft of constant thrust limits (no Doc 29 ratings)
        engines, thrust_per_engine_min_n, thrust_per_engine_max_n = 1.0, -1.0, 1.0
        thrust_max_coeffs = thrust_idle_coeffs = None

    on = Constraints(0.4, -0.1, 0.0, math.inf, math.radians(5.0), math.radians(-3.5), 0.0)
    for chi_deg, gamma_deg, want in [
            (0.0, -3.0, -0.5 / 3.5),             # inside: the margin to the nearer bound, negative
            (7.5, -1.0, 0.5),                    # heading 2.5 deg beyond a 5 deg tolerance: 0.5
            (-10.0, 0.0, 1.0),                   # either side
            (1.0, -4.2, 0.2)]:                   # 0.7 deg steeper than -3.5 over a 3.5 deg range
        st.chi_rad = jnp.asarray(np.radians([30.0, 20.0, 10.0, 5.0, chi_deg]))  # only the end counts
        st.gamma_rad = jnp.asarray(np.radians([-6.0, -6.0, -5.0, -4.0, gamma_deg]))
        v = violations(st, Grid, Ac, on)
        assert float(v.established) == pytest.approx(want, abs=1e-12)
    off = Constraints(0.4, -0.1, 0.0, math.inf)
    assert float(violations(st, Grid, Ac, off).established) == -math.inf


@pytest.fixture(scope="module")
def runway_reports():
    """Two float64 reports (K = 21) of one trajectory: runway scenario, established on and off."""
    import jax.numpy as jnp

    from jaxarrival.evaluate import evaluate_trajectory
    from jaxarrival.model import build_model

    out = {}
    for enabled in ("null", "false"):
        typed, _ = load_config("evaluate", ["scenario=runway", "parameterization.nodes=21",
                                            f"constraints.established.enabled={enabled}"])
        m = build_model(typed)
        ends = m.end_points_m
        s = np.linspace(0, 1, 7)
        cp = ends[:, :1] + (ends[:, 1:] - ends[:, :1]) * s
        cp[1, 5] = 3000.0  # the last leg joins the centreline at an angle
        obs = np.array([[-20000.0, 0.0, 1000.0], [-30000.0, 5000.0, 500.0]])
        out[enabled] = evaluate_trajectory(cp, obs, m, nodes=21, dtype=jnp.float64)
    return out


def test_established_in_the_report(runway_reports):
    from jaxarrival.model.feasibility import worst_by_kind

    on, off = runway_reports["null"], runway_reports["false"]
    chi = float(on.states.chi_rad[-1])
    assert abs(math.degrees(chi)) > 5.0  # the join is not aligned ...
    assert worst_by_kind(on.violations)["established"] > 0 and not on.feasible  # ... so infeasible
    assert worst_by_kind(off.violations)["established"] is None
    assert on.awakenings == off.awakenings  # the noise does not change


# --------------------------------------------------------------------------------------------
# Populations in any coordinate system

FRAME = RunwayFrame(51.464957, -0.434048, 23.47, 270.0, "EGLL 27L")
UTM30 = "EPSG:32630"


def _geotiff(path, values, transform, crs, nodata=-1.0):
    rasterio = pytest.importorskip("rasterio")
    from rasterio.transform import Affine

    with rasterio.open(path, "w", driver="GTiff", height=values.shape[0], width=values.shape[1], count=1,
                       dtype="float64", crs=crs, transform=Affine(*transform), nodata=nodata) as ds:
        ds.write(values, 1)
    return path


def _centres(values, transform):
    a, b, c, d, e, f = transform
    rows, cols = np.nonzero(values > 0)
    return c + a * (cols + 0.5) + b * (rows + 0.5), f + d * (cols + 0.5) + e * (rows + 0.5)


VALUES = np.array([[10.0, 0.0, 3.5, 7.0], [-1.0, 2.0, 1.0, 4.0], [5.0, 6.0, 0.25, 9.0]])  # -1: nodata


def test_lonlat_and_utm_rasters_land_on_the_geodesic_positions(tmp_path):
    from jaxarrival.populations import load_population

    # longitude/latitude cells of 0.05 deg (about 3.5 km by 5.5 km), the airport inside
    t_ll = (0.05, 0.0, -0.60, 0.0, -0.05, 51.55)
    pop = load_population({"kind": "raster", "path": str(_geotiff(tmp_path / "ll.tif", VALUES, t_ll, "EPSG:4326"))},
                          FRAME)
    lon, lat = _centres(VALUES, t_ll)
    ex, ey = expected_xy(FRAME, lon, lat)
    assert np.max(np.hypot(pop.x_m - ex, pop.y_m - ey)) < 1.0
    assert pop.residents.sum() == VALUES[VALUES > 0].sum()  # counts kept, exactly
    # UTM zone 30N cells of 4 km round the same place
    e0, n0 = pyproj.Transformer.from_crs("EPSG:4326", UTM30, always_xy=True).transform(-0.6, 51.55)
    t_utm = (4000.0, 0.0, e0, 0.0, -4000.0, n0)
    pop_u = load_population({"kind": "raster", "path": str(_geotiff(tmp_path / "utm.tif", VALUES, t_utm, UTM30))},
                            FRAME)
    e, n = _centres(VALUES, t_utm)
    lon_u, lat_u = pyproj.Transformer.from_crs(UTM30, "EPSG:4326", always_xy=True).transform(e, n)
    ex, ey = expected_xy(FRAME, np.asarray(lon_u), np.asarray(lat_u))
    assert np.max(np.hypot(pop_u.x_m - ex, pop_u.y_m - ey)) < 1.0
    assert pop_u.residents.tolist() == VALUES[VALUES > 0].tolist()
    # the extent is the outline's: it holds every observer
    x0, x1, y0, y1 = pop_u.extent_m
    assert x0 < pop_u.x_m.min() and pop_u.x_m.max() < x1 and y0 < pop_u.y_m.min() and pop_u.y_m.max() < y1


def test_the_same_cells_in_two_systems_agree_within_a_metre(tmp_path):
    """A UTM raster and a lon/lat points CSV of its cell centres (9 decimals) give one frame."""
    from jaxarrival.populations import load_population

    e0, n0 = 690000.0, 5710000.0
    t_utm = (2500.0, 0.0, e0, 0.0, -2500.0, n0)
    tif = _geotiff(tmp_path / "utm.tif", VALUES, t_utm, UTM30)
    e, n = _centres(VALUES, t_utm)
    lon, lat = pyproj.Transformer.from_crs(UTM30, "EPSG:4326", always_xy=True).transform(e, n)
    csv_path = tmp_path / "pts.csv"
    csv_path.write_text("pop,lat,lon\n" + "".join(f"{float(p)!r},{la:.9f},{lo:.9f}\n"
                                                  for p, la, lo in zip(VALUES[VALUES > 0], lat, lon)))
    a = load_population({"kind": "raster", "path": str(tif)}, FRAME)
    b = load_population({"kind": "points", "path": str(csv_path)}, FRAME)
    assert np.max(np.hypot(a.x_m - b.x_m, a.y_m - b.y_m)) < 1.0
    assert a.residents.tolist() == b.residents.tolist()
    # the same grid as ESRI ASCII: CRS from population.crs, or from a .prj beside it
    rows = "\n".join(" ".join(repr(float(v)) for v in r) for r in VALUES)
    asc = tmp_path / "utm.asc"
    asc.write_text(f"ncols 4\nnrows 3\nxllcorner {e0!r}\nyllcorner {n0 - 3 * 2500.0!r}\ncellsize 2500\n"
                   f"NODATA_value -1\n{rows}\n")
    c = load_population({"kind": "raster", "path": str(asc), "crs": UTM30}, FRAME)
    assert np.array_equal(c.x_m, a.x_m) and np.array_equal(c.y_m, a.y_m)
    with pytest.raises(InputError, match="population.crs: .* says nothing of its coordinate system"):
        load_population({"kind": "raster", "path": str(asc)}, FRAME)
    (tmp_path / "utm.prj").write_text(pyproj.CRS(UTM30).to_wkt())
    d = load_population({"kind": "raster", "path": str(asc)}, FRAME)
    assert np.array_equal(d.x_m, a.x_m)
    with pytest.raises(InputError, match="population.crs: not a coordinate system"):
        load_population({"kind": "raster", "path": str(asc), "crs": "EPSG:0"}, FRAME)


def test_points_and_crs_settings_errors(tmp_path):
    from jaxarrival.populations import load_population

    p = tmp_path / "p.csv"
    p.write_text("lat,lon,pop\n51.5,-0.5,10\n")
    with pytest.raises(InputError, match="needs a runway scenario"):
        load_population({"kind": "points", "path": str(p)})
    with pytest.raises(InputError, match="population.crs: .* only kind 'raster'"):
        load_population({"kind": "csv", "path": str(p), "crs": "EPSG:4326"})
    for text, part in [("lat,lon,people\n", "unknown column 'people'"), ("lat,lon,pop\n95,0,1\n", "outside"),
                       ("lat,lon\n1,2\n", "missing column 'pop'"), ("lat,lon,pop\n51,0,-3\n", "negative")]:
        p.write_text(text)
        with pytest.raises(InputError, match=part):
            load_population({"kind": "points", "path": str(p)}, FRAME)


@pytest.mark.parametrize("override, part", [
    ("geo_outputs.contour_step_m=10", "geo_outputs.contour_step_m: must be at least 50 m"),
    ("geo_outputs.sel_levels_db=[80,70]", "geo_outputs.sel_levels_db: must be finite levels in increasing order"),
])
def test_geo_outputs_settings(override, part):
    with pytest.raises(InputError, match=part):
        load_config("config", ["scenario=runway", override])


def test_the_runway_read_is_recorded(runways_csv):
    from jaxarrival.geo.scenario import runway_report
    from jaxarrival.io.rundir import file_sha256

    typed, _ = load_config("evaluate", ["scenario=ourairports", f"scenario.runway.runways_csv={runways_csv}",
                                        "scenario.runway.airport=kjfk", "scenario.runway.ident=13l"])
    ends = scenario_end_points(typed.scenario)
    pts = np.array([[ends.initial.x_m, ends.final.x_m], [ends.initial.y_m, ends.final.y_m],
                    [ends.initial.h_ft * FT_TO_M, ends.final.h_ft * FT_TO_M]])
    rec = runway_report(ends.frame, pts)
    assert (rec["name"], rec["airport"], rec["ident"]) == ("KJFK 13L", "KJFK", "13L")
    assert (rec["elevation_ft"], rec["course_true_deg"], rec["displaced_threshold_ft"]) == (13.0, 121.0, 905.0)
    # the landing threshold: 905 ft beyond the runway's end along the course
    lon, lat, _ = GEOD.fwd(-73.790199, 40.657799, 121.0, 905 * FT_TO_M)
    assert (rec["longitude_deg"], rec["latitude_deg"]) == pytest.approx((lon, lat), abs=1e-12)
    assert file_sha256(runways_csv, "x") in rec["source"] and str(runways_csv) in rec["source"]
    ini = rec["points"]["initial"]
    assert (ini["distance_nm"], ini["angle_off_centreline_deg"], ini["height_ft"]) == pytest.approx((31.9, 11.7, 10000.0))
    assert ini["bearing_true_deg"] == pytest.approx((121.0 + 180.0 + 11.7) % 360.0)
    assert ini["altitude_ft"] == pytest.approx(10013.0)
    # the frame back from the record is the frame
    back = RunwayFrame.from_record(rec)
    assert back.from_lonlat(ini["longitude_deg"], ini["latitude_deg"]) == pytest.approx(
        (ends.initial.x_m, ends.initial.y_m), abs=1e-6)
    # a departure from that end: the end's course as read, the frame's x axis turned round
    dep = scenario_end_points(typed.scenario, reverse_course=True).frame.record()
    assert (dep["course_true_deg"], dep["frame_x_true_deg"]) == (121.0, 301.0)
